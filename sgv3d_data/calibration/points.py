"""The ground-control file: a CSV with the header ``u,v,x,y``.

One point per line: pixel ``(u, v)`` (origin at the top-left pixel's centre, u right, v
down) and its road position ``(x, y)`` in metres, in any right-handed frame on the road
(e.g. x east and y north; a lane mark, a stop-line corner or a GPS-surveyed point).
Blank lines and lines starting with ``#`` are skipped; other columns are ignored.

>>> import tempfile, pathlib
>>> path = pathlib.Path(tempfile.mkdtemp()) / "points.csv"
>>> _ = path.write_text("u,v,x,y\\n960,790,20,0\\n# a comment\\n400,700,22,7.5\\n")
>>> pts = read_points_csv(path)
>>> pts.xy.tolist(), pts.names
([[20.0, 0.0], [22.0, 7.5]], ('point 1 (line 2)', 'point 2 (line 4)'))
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from sgv3d_data.calibration.fit import CalibrationInputError, ControlPoints

COLUMNS = ("u", "v", "x", "y")


def read_points_csv(path: Path) -> ControlPoints:
    """Read the control points of ``path``; CalibrationInputError naming the file and line."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise CalibrationInputError(f"{path}: cannot read the control points ({err})") from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise CalibrationInputError(f"{path}: empty control-point file (header u,v,x,y expected)")
    header = [h.strip().lower() for h in next(csv.reader([lines[0][1]]))]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise CalibrationInputError(f"{path}: line {lines[0][0]}: header must name u,v,x,y (missing {','.join(missing)})")
    index = [header.index(c) for c in COLUMNS]
    rows, names = [], []
    for number, line in lines[1:]:
        cells = next(csv.reader([line]))
        try:
            rows.append([float(cells[i]) for i in index])
        except (IndexError, ValueError):
            raise CalibrationInputError(f"{path}: line {number}: expected four numbers u,v,x,y, got {line!r}") from None
        names.append(f"point {len(rows)} (line {number})")
    values = np.array(rows, np.float64).reshape(-1, 4)
    return ControlPoints(uv=values[:, :2], xy=values[:, 2:], names=tuple(names))
