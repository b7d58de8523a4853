"""Tutorial 7: from a robot log to guaranteed torque bands.

A log of a UR5 (positions, torques, no velocities, irregular sampling) is
written to an NPZ file, read back as a user's log would be, turned into strips
of the URDF regressor with friction columns, and identified: the smallest noise
bound the training part admits, the estimators fed with 5 % more, and their
guaranteed torque intervals on the held-out part.

The log is made by the library's own dynamics (``synthetic_log``): a payload
and joint friction the URDF does not know, a Stribeck bump and a torque ripple
no model column can represent, sensor noise and quantisation.

Run: ``python examples/07_identification.py``.
"""

import os
import tempfile

import numpy as np

from setmembership.experiments.identify import identify, render_widths
from setmembership.identification import load_log, save_log, synthetic_log
from setmembership.plants.urdf import URDFArm


def main():
    arm = URDFArm.from_example("ur5", friction=("viscous", "coulomb", "offset"))
    print(f"{arm}: {arm.n_base} base + {arm.n_params - arm.n_base} friction parameters")
    made = synthetic_log(arm, duration=8.0, rate=500.0, seed=7, velocities=False, substep=1e-3)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "ur5_log.npz")
        save_log(path, made)
        log = load_log(path, n_dof=arm.n_dof)             # what a user does with their file
    dt = np.diff(log.t)
    print(f"log: {log.t.size} samples over {log.t[-1]:.2f} s, dt {1e3 * dt.min():.2f} to {1e3 * dt.max():.2f} ms, "
          f"velocities: {'yes' if log.qd is not None else 'no'}")

    res = identify(arm, log, cutoff=5.0, split=0.7, margin=1.05, exact_rows=24)
    rec = res.train.record
    print(f"strips: grid {1e3 * rec.dt:.2f} ms, low-pass {rec.cutoff_hz:g} Hz (order {rec.order}, zero phase), "
          f"{rec.edge_samples} edge samples dropped, decimation {rec.decimation} -> {rec.rate_hz:.1f} Hz")
    print(f"  {res.train.y.size} training strips, {res.test.y.size} held-out strips")
    sb = res.bound
    print(f"smallest consistent bound s* = {sb.s:.4f} x the joint scales")
    print("  joint scales (N m): " + ", ".join(f"{c:.4f}" for c in res.train.scales))
    print("  active samples per joint: " + ", ".join(str(len(a["samples"])) for a in sb.active))
    for name, f in res.fit.items():
        print(f"  {name:14s} at 1.05 s*: {f['inconsistent']} inconsistent, {f['updated']} updates")
    print(render_widths(res))


if __name__ == "__main__":
    main()
