"""The raw NGSIM trajectory format (US-101 / I-80 ``trajectories-*.txt``) and its units.

The public release has 18 whitespace-separated columns without a header; the CSV export on
data.transportation.gov has a header and a few extra columns. Positions and lengths are in feet,
speeds in ft/s, accelerations in ft/s^2, frames at 10 Hz, ``Lane_ID`` counted from the left
(median) lane = 1. Files written by :mod:`gava_lab.data.sumo` add a 19th column,
``Automation_Type`` (0 human, 1 ACC, 2 CACC).
"""

FEET_PER_METRE = 1.0 / 0.3048
METRES_PER_FOOT = 0.3048
FRAME_RATE_HZ = 10

NGSIM_COLUMNS = (
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",  # ms since epoch
    "Local_X",  # ft, lateral, from the left edge of the section
    "Local_Y",  # ft, longitudinal, in the direction of travel
    "Global_X",
    "Global_Y",
    "v_Length",  # ft
    "v_Width",  # ft
    "v_Class",  # 1 motorcycle, 2 auto, 3 truck
    "v_Vel",  # ft/s
    "v_Acc",  # ft/s^2
    "Lane_ID",  # 1 = leftmost lane
    "Preceding",  # vehicle id, 0 if none
    "Following",
    "Space_Headway",  # ft
    "Time_Headway",  # s
)
AUTOMATION_COLUMN = "Automation_Type"  # gava-lab extension: 0 human, 1 ACC, 2 CACC

# Extra columns of the data.transportation.gov CSV export; read and ignored.
NGSIM_CSV_EXTRA_COLUMNS = (
    "O_Zone",
    "D_Zone",
    "Int_ID",
    "Section_ID",
    "Direction",
    "Movement",
    "Location",
)

INTEGER_COLUMNS = (
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "v_Class",
    "Lane_ID",
    "Preceding",
    "Following",
)

AUTOMATION_HUMAN, AUTOMATION_ACC, AUTOMATION_CACC = 0, 1, 2
AUTOMATION_NAMES = ("human", "ACC", "CACC")  # indexed by the automation code above
CLASS_NAMES = {1: "motorcycle", 2: "car", 3: "truck"}
