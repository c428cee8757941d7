"""Writes the C3D fixtures of fixtures/recordings/ from the Motive CSV fixture.

The same recording, task1_short.csv (a Motive CSV export, Y up, metres), is written as
three C3D files by two independent writers, so that hirl-scene's C3D reader is tested on
files it did not write:

- task1_short.c3d:       the `c3d` package, float points (POINT:SCALE < 0), millimetres;
- task1_short_int.c3d:   the `c3d` package, 16-bit integer points (POINT:SCALE = 0.1 mm);
- task1_short_ezc3d.c3d: the `ezc3d` package, float points, millimetres.

Every rigid body becomes one labelled point (its name as the label) at its position. The
axes are turned from Motive's Y up to the Z up usual in C3D: (X, Y, Z) -> (X, -Z, Y), a
proper rotation. A body lost in a frame (empty cells) is written as not seen: residual -1
for `c3d`, NaN coordinates for `ezc3d` (as each package does).

Needs numpy, c3d and ezc3d, which the project's peer virtualenv does not carry; use a
scratch one:

    python3 -m venv /tmp/c3dvenv && /tmp/c3dvenv/bin/pip install numpy c3d ezc3d
    /tmp/c3dvenv/bin/python xtask/python/make_c3d_fixtures.py
"""

import csv
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "fixtures" / "recordings"
UNITS = {"Meters": 1000.0, "Centimeters": 10.0, "Millimeters": 1.0}


def read_motive(path):
    """Rigid-body positions of a Motive CSV export, in millimetres, Motive's axes."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = dict(zip(rows[0][0::2], rows[0][1::2]))
    rate = float(header["Export Frame Rate"])
    scale = UNITS[header["Length Units"]]
    described = {r[1]: r for r in rows[1:8] if len(r) > 1 and r[0] == ""}
    kinds, names, quantities = described["Type"], described["Name"], described[""]
    axes = next(r for r in rows if r and r[0] == "Frame")
    data = [r for r in rows[rows.index(axes) + 1 :] if r]
    labels, columns = [], []
    for j in range(2, len(axes)):
        if kinds[j] != "Rigid Body" or quantities[j] != "Position":
            continue
        if names[j] not in labels:
            labels.append(names[j])
            columns.append({})
        columns[labels.index(names[j])][axes[j]] = j
    points = np.full((len(data), len(labels), 3), np.nan)
    for f, row in enumerate(data):
        for p, cols in enumerate(columns):
            cells = [row[cols[a]] for a in "XYZ"]
            if all(c != "" for c in cells):
                x, y, z = (float(c) * scale for c in cells)
                points[f, p] = (x, -z, y)  # Y up -> Z up
    return rate, labels, points


def write_c3d(path, rate, labels, points, scale):
    import c3d

    writer = c3d.Writer(point_rate=rate, point_scale=scale, point_units="mm  ")
    frames = []
    for f in range(points.shape[0]):
        pts = np.zeros((points.shape[1], 5), dtype=np.float32)
        for p in range(points.shape[1]):
            if np.isnan(points[f, p, 0]):
                pts[p, 3] = -1.0
            else:
                pts[p, :3] = points[f, p]
                pts[p, 3] = 0.5
        frames.append((pts, np.zeros((0, 0), dtype=np.float32)))
    writer.add_frames(frames)
    writer.set_point_labels(labels)
    writer.set_screen_axis(X="+X", Y="+Z")
    with open(path, "wb") as h:
        writer.write(h)


def write_ezc3d(path, rate, labels, points):
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = labels
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    data = np.ones((4, points.shape[1], points.shape[0]))
    data[:3] = np.transpose(points, (2, 1, 0))
    c["data"]["points"] = data
    c.write(str(path))


def main():
    source = FIXTURES / "task1_short.csv"
    rate, labels, points = read_motive(source)
    write_c3d(FIXTURES / "task1_short.c3d", rate, labels, points, scale=-0.1)
    write_c3d(FIXTURES / "task1_short_int.c3d", rate, labels, points, scale=0.1)
    write_ezc3d(FIXTURES / "task1_short_ezc3d.c3d", rate, labels, points)
    lost = int(np.isnan(points[:, :, 0]).sum())
    print(f"wrote 3 C3D files: {points.shape[0]} frames, {len(labels)} points, {lost} samples not seen")


if __name__ == "__main__":
    sys.exit(main())
