"""The peers' ``.mat`` files in one namespace, as before the reader and the exporter were split:
reading and import in :mod:`gava_lab.data.readers.mat`, export in :mod:`gava_lab.data.mat_export`."""

from gava_lab.data.mat_export import export_mat
from gava_lab.data.readers.mat import (
    CSLSTM,
    GRID_CELLS,
    LAYOUTS,
    STDAN,
    STDAN4,
    Layout,
    MatContents,
    MatSource,
    MoCADSource,
    detect_layout,
    import_mat,
    read_mat_file,
    split_files,
)

__all__ = [
    "CSLSTM", "GRID_CELLS", "LAYOUTS", "STDAN", "STDAN4", "Layout", "MatContents", "MatSource", "MoCADSource",
    "detect_layout", "export_mat", "import_mat", "read_mat_file", "split_files",
]
