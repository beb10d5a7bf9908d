"""MVN network stream parsing throughput (datagrams/s), side by side in one run.

Usage: python benchmarks/mvn_stream_parse.py [--frames 20000] [--json]

Builds full-body frames (23 segments, types 21 and 02, 800–1000-byte datagrams), then times
(a) the bare protocol decoder and (b) the receiver's feed() (decoding plus the newest-sample
logic), and (c) the same with one garbage datagram per valid one.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from sracomp.io.mvn_protocol import Reassembler, decode_datagram
from sracomp.io.mvn_stream import MvnReceiver, MvnSender
from sracomp.io.mvnx import frames_from_trajectory
from sracomp.motion.presets import make_trajectory


def best_rate(fn, datagrams: list[bytes], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn(datagrams)
        best = min(best, time.perf_counter() - start)
    return len(datagrams) / best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    traj = make_trajectory("random3d")
    sender = MvnSender("127.0.0.1", 9)
    frames = list(frames_from_trajectory(traj, rate=60.0))
    datagrams: list[bytes] = []
    k = 0
    while len(datagrams) < 2 * args.frames:
        datagrams += sender.datagrams(frames[k % len(frames)], k, k * 16)
        k += 1
    sender.close()
    rng = np.random.default_rng(0)
    garbage = [
        bytes(rng.integers(0, 256, size=int(rng.integers(0, 900)), dtype=np.uint8))
        for _ in datagrams
    ]
    mixed = [d for pair in zip(datagrams, garbage, strict=True) for d in pair]

    def decode_only(ds: list[bytes]) -> None:
        re = Reassembler()
        for d in ds:
            decode_datagram(d, re)

    def receive(ds: list[bytes]) -> None:
        rx = MvnReceiver(port=None)
        for d in ds:
            rx.feed(d, 0.0)

    rows = {
        "decode": best_rate(decode_only, datagrams, args.repeat),
        "receiver": best_rate(receive, datagrams, args.repeat),
        "receiver_with_garbage": best_rate(receive, mixed, args.repeat),
    }
    size = sum(len(d) for d in datagrams) / len(datagrams)
    out = {
        "datagrams": len(datagrams),
        "mean_bytes": size,
        "datagrams_per_s": rows,
        "receiver_vs_decode": rows["receiver"] / rows["decode"],
        "samples_per_s_receiver": rows["receiver"] / 2,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{len(datagrams)} datagrams of {size:.0f} bytes on average (types 21 + 02, 23 segments)")
    for name, rate in rows.items():
        print(f"  {name:24s} {rate:10.0f} datagrams/s")
    print(f"  receiver / decode        {out['receiver_vs_decode']:10.2f}")
    print(f"  full-body samples/s      {out['samples_per_s_receiver']:10.0f} (MVN streams 60–240)")


if __name__ == "__main__":
    main()
