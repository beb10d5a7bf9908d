"""Optical motion capture inputs: C3D and BVH read speed (MB/s) and round-trip error.

Usage: python -m benchmarks.timing.mocap_read [--minutes 2] [--json]

Writes, from one known torso motion (sway, squat and turn), a C3D file of a marker set (4 torso
markers + 36 others, 100 Hz, mm, float32 as Vicon writes it) and a BVH file of a 23-joint
skeleton (120 Hz, cm), reads the torso back with sracomp's readers and prints the speed and the
largest error against the known motion (position mm, orientation degrees).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from sracomp.io.bvh import read_bvh_torso, write_bvh
from sracomp.io.c3d_markers import read_c3d_torso, write_c3d_markers
from sracomp.spatial import quat_to_matrix

BACK = np.array([[0.0, 0.1, 0.05], [0.0, -0.1, 0.05], [-0.05, 0.0, -0.1], [-0.04, 0.05, 0.12]])


def motion(n: int, rate: float) -> tuple[np.ndarray, Rotation]:
    t = np.arange(n) / rate
    p = np.column_stack(
        (0.05 * np.sin(0.7 * t), 0.08 * np.sin(0.4 * t), 1.3 + 0.04 * np.sin(0.9 * t))
    )
    rot = Rotation.from_euler(
        "ZYX", np.column_stack((0.3 * np.sin(0.5 * t), 0.2 * np.sin(0.8 * t), 0.1 * t))
    )
    return p, rot


def angle_deg(r_a: np.ndarray, r_b: np.ndarray) -> np.ndarray:
    return np.degrees(Rotation.from_matrix(np.einsum("nji,njk->nik", r_a, r_b)).magnitude())


def bench_c3d(folder: Path, minutes: float) -> dict[str, float]:
    rate = 100.0
    n = int(minutes * 60 * rate)
    p, rot = motion(n, rate)
    r = rot.as_matrix()
    torso = p[:, None, :] + np.einsum("nij,mj->nmi", r, BACK)
    others = np.random.default_rng(0).uniform(-1, 1, size=(n, 36, 3)) + [0, 0, 1]
    labels = ["RBAK", "LBAK", "T10", "C7"] + [f"M{i:02d}" for i in range(36)]
    path = folder / "take.c3d"
    write_c3d_markers(path, np.concatenate((torso, others), axis=1), labels, rate)
    start = time.perf_counter()
    got = read_c3d_torso(path, labels[:4])
    elapsed = time.perf_counter() - start
    want_p = p + r @ BACK.mean(axis=0)
    want_r = np.einsum("nij,kj->nik", r, r[0])
    got_r = np.array([quat_to_matrix(q) for q in got.trajectory.q])
    size = path.stat().st_size / 1e6
    return {
        "frames": n,
        "markers": 40,
        "MB": size,
        "s": elapsed,
        "MB_per_s": size / elapsed,
        "max_pos_error_mm": 1000 * float(np.max(np.linalg.norm(got.trajectory.p - want_p, axis=1))),
        "max_rot_error_deg": float(np.max(angle_deg(got_r, want_r))),
    }


def bench_bvh(folder: Path, minutes: float) -> dict[str, float]:
    rate = 120.0
    n = int(minutes * 60 * rate)
    chain = [
        ("Hips", -1, [0, 0, 0]), ("Spine", 0, [0, 10, 0]), ("Spine1", 1, [0, 10, 0]),
        ("Spine2", 2, [0, 10, 2]), ("Neck", 3, [0, 15, 0]), ("Head", 4, [0, 10, 0]),
    ]  # fmt: skip
    limbs = []
    for side, x in (("Right", -1), ("Left", 1)):
        limbs += [
            (f"{side}Shoulder", 3, [5 * x, 12, 0]), (f"{side}Arm", -2, [12 * x, 0, 0]),
            (f"{side}ForeArm", -2, [28 * x, 0, 0]), (f"{side}Hand", -2, [25 * x, 0, 0]),
            (f"{side}UpLeg", 0, [9 * x, -5, 0]), (f"{side}Leg", -2, [0, -45, 0]),
            (f"{side}Foot", -2, [0, -42, 0]), (f"{side}Toe", -2, [0, -5, 12]),
        ]  # fmt: skip
    joints: list[tuple[str, int, np.ndarray]] = []
    for name, parent, off in chain + limbs:
        parent = len(joints) - 1 if parent == -2 else parent
        joints.append((name, parent, np.array(off, dtype=float)))
    p, rot = motion(n, rate)
    # the root carries the whole motion (Y-up, cm): Spine2 at rest sits 32 cm above the root
    m = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # Y-up → Z-up
    r_bvh = np.einsum("ji,njk,kl->nil", m, rot.as_matrix(), m)  # Mᵀ R M
    angles = np.zeros((n, len(joints), 3))
    angles[:, 0] = Rotation.from_matrix(r_bvh).as_euler("ZXY", degrees=True)
    root = 100.0 * (p @ m)  # Mᵀ p, in cm
    path = folder / "take.bvh"
    write_bvh(path, joints, root, angles, 1.0 / rate)
    start = time.perf_counter()
    got = read_bvh_torso(path, "Spine2")
    elapsed = time.perf_counter() - start
    spine2_rest = sum(joints[j][2] for j in (1, 2, 3)) / 100.0  # m, BVH axes
    want_p = p + np.einsum("nij,j->ni", rot.as_matrix(), m @ spine2_rest)
    got_r = np.array([quat_to_matrix(q) for q in got.trajectory.q])
    size = path.stat().st_size / 1e6
    return {
        "frames": n,
        "joints": len(joints),
        "MB": size,
        "s": elapsed,
        "MB_per_s": size / elapsed,
        "units_detected": got.units,
        "max_pos_error_mm": 1000 * float(np.max(np.linalg.norm(got.trajectory.p - want_p, axis=1))),
        "max_rot_error_deg": float(np.max(angle_deg(got_r, rot.as_matrix()))),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=2.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = {
            "c3d": bench_c3d(Path(tmp), args.minutes),
            "bvh": bench_bvh(Path(tmp), args.minutes),
        }
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    for kind, r in rows.items():
        what = f"{r.get('markers', r.get('joints'))} {'markers' if kind == 'c3d' else 'joints'}"
        print(
            f"{kind.upper()}: {r['frames']} frames, {what}, {r['MB']:.1f} MB read in "
            f"{r['s']:.2f} s "
            f"= {r['MB_per_s']:.1f} MB/s; round trip max error {r['max_pos_error_mm']:.4f} mm, "
            f"{r['max_rot_error_deg']:.5f}°"
            + (f"; units detected: {r['units_detected']}" if kind == "bvh" else "")
        )


if __name__ == "__main__":
    main()
