"""Prints the surge front of a floodsph run: the largest x reached by the water in each frame.

Usage:  python examples/surge_front.py OUT        (OUT: the frames directory of `simulate`)

This is what a user types in pandas; `pandas.read_parquet` reads every `frame_*.parquet` of the
directory as one table (the checkpoint `_checkpoint.bin` and unfinished `.frame_*` files are
ignored). Output: one line per frame, `frame time_s front_x_m`.
"""
import sys

import pandas as pd


def main() -> None:
    if len(sys.argv) != 2:
        sys.exit("usage: surge_front.py OUT")
    df = pd.read_parquet(sys.argv[1], columns=["frame", "time", "x"])
    front = df.groupby("frame").agg(time=("time", "first"), front=("x", "max"))
    print("frame time_s front_x_m")
    for frame, row in front.iterrows():
        print(f"{frame} {row.time:.6f} {row.front:.6f}")


if __name__ == "__main__":
    main()
