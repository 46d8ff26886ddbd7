"""Sample extraction settings: what :mod:`gava_lab.data.preprocess` uses to cut samples from a
track table, recorded in every store's ``meta['settings']`` (also by readers that build a store
directly, such as :mod:`gava_lab.data.readers.mat`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from functools import lru_cache

from omegaconf import OmegaConf

from gava_lab.config import conf_dir
from gava_lab.data.grid import DEFAULT_AREA, DetectionArea

PREPROCESS_VERSION = 3  # 3: tracks split at missing frames
SPLIT_CONVENTIONS = {
    "vehicle_id": "by vehicle id within each recording (CS-LSTM): id <= round(0.7 max) train, "
    "<= round(0.8 max) val, else test; neighbours restricted to the sample's own split",
    "rows": "consecutive 70/10/20 of each recording's sample rows in (vehicle id, frame) order (STDAN); "
    "tracks shared by all splits; vehicles straddling a boundary appear once per split",
    "test_only": "every vehicle in test, no train or validation samples: for scoring a trained model on files "
    "given at evaluation time (gava-lab eval use_run_data=false)",
}


@dataclass(frozen=True)
class PreprocessSettings:
    """Sample extraction settings (frames at 10 Hz, lengths in metres). The defaults live in
    ``conf/preprocessing/default.yaml`` only: :meth:`default`."""

    t_h: int
    t_f: int
    d_s: int
    lat_window: int
    lon_future: int
    lon_past: int
    braking_ratio: float
    accelerating_ratio: float
    detection_area: DetectionArea
    split: str
    split_fractions: tuple[float, float, float]
    version: int = field(default=PREPROCESS_VERSION)

    @classmethod
    def default(cls, **changes) -> "PreprocessSettings":
        """The settings of ``conf/preprocessing/default.yaml`` (its detection area: the default
        one), with ``changes``."""
        return cls(**{**_default_values(), **changes})

    def __post_init__(self) -> None:
        if self.split not in SPLIT_CONVENTIONS:
            raise ValueError(
                f"preprocessing.split: unknown convention {self.split!r}; expected one of {sorted(SPLIT_CONVENTIONS)}"
            )
        if len(self.split_fractions) != 3 or abs(sum(self.split_fractions) - 1) > 1e-9:
            raise ValueError(f"preprocessing.split_fractions must be 3 numbers summing to 1, got {self.split_fractions}")
        if min(self.split_fractions) <= 0:
            raise ValueError(f"preprocessing.split_fractions: every split (train, val, test) needs a share > 0, got "
                             f"{list(self.split_fractions)}")
        for name in ("t_h", "t_f", "d_s", "lat_window", "lon_future", "lon_past"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"preprocessing.{name}: expected a number of frames >= 1, got {value!r}")
        for name in ("braking_ratio", "accelerating_ratio"):
            if not getattr(self, name) > 0:
                raise ValueError(f"preprocessing.{name}: expected a ratio > 0, got {getattr(self, name)!r}")
        if not isinstance(self.detection_area, DetectionArea):
            object.__setattr__(self, "detection_area", DetectionArea.from_config(self.detection_area))
        if self.t_h % self.d_s or self.t_f % self.d_s:
            raise ValueError("preprocessing.t_h and t_f must be multiples of d_s")

    @property
    def hist_steps(self) -> int:
        return self.t_h // self.d_s + 1

    @property
    def fut_steps(self) -> int:
        return self.t_f // self.d_s

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


@lru_cache(maxsize=1)
def _default_values() -> dict:
    values = OmegaConf.to_container(OmegaConf.load(conf_dir() / "preprocessing" / "default.yaml"))
    values.pop("defaults", None)
    return {**values, "split_fractions": tuple(values["split_fractions"]), "detection_area": DEFAULT_AREA}
