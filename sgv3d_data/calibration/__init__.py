"""A user's own fixed camera: calibration from ground control points (``ssdg calibrate``)
and the calibration file that ``ssdg import-video`` reads."""
