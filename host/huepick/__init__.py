"""HuePick host: colour detection, camera calibration, table projection and the serial link to the arm."""

__version__ = "0.1.0"
