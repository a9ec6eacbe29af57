"""Read a floodsph run with pandas: the frames, the gauges and the loads.

    python examples/pandas/flood_analysis.py OUT [PLOTS]

OUT is a `simulate -o OUT` directory. Prints one line per quantity and, with PLOTS, draws
three PNG figures there: the water depth over the ground at the last frame (from the
particles), the history of every pressure and level gauge, and the load on the most loaded
objects. `make test` runs it on a small run (tests/pandas_example.rs), so it cannot rot.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq


def main() -> int:
    if len(sys.argv) not in (2, 3):
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    out = Path(sys.argv[1])
    plots = Path(sys.argv[2]) if len(sys.argv) == 3 else None

    # Every frame in one table (pyarrow skips the `_` files: checkpoint, gauges, loads).
    frames = pd.read_parquet(out)
    last = frames[frames.frame == frames.frame.max()]
    scene = json.loads(pq.read_schema(next(out.glob("frame_*.parquet"))).metadata[b"floodsph.scene"])
    mass = scene["physics"]["particle_mass"]
    print(f"frames: {frames.frame.nunique()}, {len(last)} particles at t = {last.time.iloc[0]:.3f} s")

    # Depth over the ground: each particle's volume m / rho spread over its column's cell.
    cell = 2.0 * scene["particle_spacing"]
    volume = mass / last.density
    x_edges = np.arange(last.x.min(), last.x.max() + cell, cell)
    y_edges = np.arange(last.y.min(), last.y.max() + cell, cell)
    depth, _, _ = np.histogram2d(last.x, last.y, bins=(x_edges, y_edges), weights=volume)
    depth /= cell * cell
    print(f"depth map: {depth.shape[0]} x {depth.shape[1]} cells of {cell:.3g} m, deepest {depth.max():.3f} m")

    gauges_path = out / "_gauges.parquet"
    gauges = pd.read_parquet(gauges_path) if gauges_path.exists() else None
    if gauges is not None:
        units = json.loads(pq.read_schema(gauges_path).metadata[b"floodsph.units"])
        for column in gauges.columns.drop("time"):
            print(f"gauge {column}: max {gauges[column].max():.6g} {units[column]}")

    loads_path = out / "_loads.parquet"
    loads = pd.read_parquet(loads_path) if loads_path.exists() else None
    if loads is not None:
        loads["magnitude"] = np.sqrt(loads.fx**2 + loads.fy**2 + loads.fz**2)
        peak = loads.groupby("object").magnitude.max().sort_values(ascending=False)
        for name, value in peak.head(5).items():
            print(f"load {name}: peak {value:.6g} N")

    if plots is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        plots.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(figsize=(7, 4))
        image = ax.imshow(depth.T, origin="lower", extent=(x_edges[0], x_edges[-1], y_edges[0], y_edges[-1]))
        fig.colorbar(image, label="water depth (m)")
        ax.set(xlabel="x (m)", ylabel="y (m)", title=f"depth at t = {last.time.iloc[0]:.2f} s")
        fig.savefig(plots / "depth_map.png", dpi=100)
        plt.close(fig)
        if gauges is not None:
            # One panel per unit: pressures (Pa), levels (m), velocities (m/s).
            kinds = [u for u in ("Pa", "m", "m/s") if u in units.values()]
            fig, axes = plt.subplots(len(kinds), 1, figsize=(7, 2.5 * len(kinds)), sharex=True, squeeze=False)
            for ax, unit in zip(axes[:, 0], kinds):
                for column in gauges.columns.drop("time"):
                    if units[column] == unit:
                        ax.plot(gauges.time, gauges[column], label=column)
                ax.set(ylabel=unit)
                ax.legend()
            axes[-1, 0].set(xlabel="t (s)")
            axes[0, 0].set(title="gauges")
            fig.savefig(plots / "gauges.png", dpi=100)
            plt.close(fig)
        if loads is not None:
            fig, ax = plt.subplots(figsize=(7, 4))
            for name in peak.head(5).index:
                one = loads[loads.object == name]
                ax.plot(one.time, one.magnitude, label=name)
            ax.set(xlabel="t (s)", ylabel="|F| (N)", title="load on the model's objects")
            ax.legend()
            fig.savefig(plots / "loads.png", dpi=100)
            plt.close(fig)
        print(f"plots: {plots}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
