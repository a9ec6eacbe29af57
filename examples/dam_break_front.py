"""Compares the surge front of a floodsph dam break with the experiments, in non-dimensional form.

Usage:  python examples/dam_break_front.py OUT A        (OUT: frames directory; A: column width, m)

The front is the 99th percentile of the particles' x (robust to the droplets a WCSPH front
sheds) plus half a particle spacing (a particle stands for a cube of side s, so Z = 1 at t = 0),
measured from the back wall at x = 0. T = t sqrt(2 g / A), Z = front / A, the scaling of
Martin & Moyce (1952) and Koshizuka & Oka (1996), whose digitised fronts are read from
tests/data/reference/ (the same data and front definition as tests/simulate_physics.rs).
Output: one line per frame, `T Z_sph Z_martin_moyce Z_koshizuka_oka` (empty where the
experiment has no data).
"""
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

G = 9.81
REFERENCE = Path(__file__).resolve().parent.parent / "tests" / "data" / "reference"


def reference(name: str) -> pd.DataFrame:
    df = pd.read_csv(REFERENCE / name, comment="#")
    df.columns = ["T", "Z"]
    return df


def main() -> None:
    if len(sys.argv) != 3:
        sys.exit("usage: dam_break_front.py OUT A")
    out, a = Path(sys.argv[1]), float(sys.argv[2])
    first = sorted(out.glob("frame_*.parquet"))[0]
    scene = json.loads(pq.read_schema(first).metadata[b"floodsph.scene"])
    s = scene["particle_spacing"]
    df = pd.read_parquet(out, columns=["frame", "time", "x"])
    front = df.groupby("frame").agg(time=("time", "first"), x=("x", lambda x: np.percentile(x, 99)))
    mm = reference("martin_moyce_1952_front_n2_2_a2.25in.csv")
    ko = reference("koshizuka_oka_1996_front_experiment.csv")

    def at(curve: pd.DataFrame, t: float) -> str:
        if t < curve["T"].min() or t > curve["T"].max():
            return ""
        return f"{np.interp(t, curve['T'], curve['Z']):.3f}"

    print("T Z_sph Z_martin_moyce Z_koshizuka_oka")
    for _, row in front.iterrows():
        t = row.time * np.sqrt(2 * G / a)
        print(f"{t:.3f} {(row.x + 0.5 * s) / a:.3f} {at(mm, t)} {at(ko, t)}")


if __name__ == "__main__":
    main()
