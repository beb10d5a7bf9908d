"""MVN network stream: what the receiver makes of each stream variant, and how fast it parses.

Usage: python -m benchmarks.timing.mvn_stream_parse [--frames 10000] [--repeat 3] [--json]

Builds full-body frames (23 segments) and feeds them to sracomp's receiver (no socket) as each
variant of the stream a lab meets sends them:

* ``sracomp 0.1 order``  types 21 then 02 (what sracomp's simulator sent before);
* ``MVN order``          02, 20, 21 (the pose first, joint angles, then linear kinematics);
* ``old MVN header``     the same with the older header (7 reserved bytes, payload size 0);
* ``two characters``     two suits on one port with the same sample counters (follows the first);
* ``with 25 and 22``     02, 20, 21, 22 and the time code text;
* ``with garbage``       MVN order with one random datagram per valid one.

For each: datagrams/s (best of ``--repeat``), samples queued, samples with their own velocity,
and every drop and ignore by reason — the figures a user sees in the status line. Then the bare
protocol decoder for comparison (receiver / decode ratio, measured side by side).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import numpy as np

from sracomp.io.mvn_protocol import Reassembler, decode_datagram
from sracomp.io.mvn_stream import MvnReceiver, MvnSender
from sracomp.io.mvnx import frames_from_trajectory
from sracomp.motion.presets import make_trajectory


def build(frames: int, **sender_kw: object) -> list[bytes]:
    traj = make_trajectory("random3d")
    source = list(frames_from_trajectory(traj, rate=60.0))
    sender = MvnSender("127.0.0.1", 9, **sender_kw)  # type: ignore[arg-type]
    out: list[bytes] = []
    for k in range(frames):
        out += sender.datagrams(source[k % len(source)], k, round(k * 1000 / 60))
    sender.close()
    return out


def interleave(*streams: list[bytes]) -> list[bytes]:
    return [d for group in zip(*streams, strict=True) for d in group]


def run_receiver(datagrams: list[bytes]) -> MvnReceiver:
    rx = MvnReceiver(port=None, queue_size=10**7)
    for k, d in enumerate(datagrams):
        rx.feed(d, k * 1e-4)
    rx.flush()
    return rx


def best_rate(fn: Callable[[list[bytes]], object], datagrams: list[bytes], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn(datagrams)
        best = min(best, time.perf_counter() - start)
    return len(datagrams) / best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    n = args.frames
    mvn = build(n)
    rng = np.random.default_rng(0)
    garbage = [
        bytes(rng.integers(0, 256, size=int(rng.integers(0, 900)), dtype=np.uint8)) for _ in mvn
    ]
    # two characters: same counters, character 1 (sent first) and 0
    bob = build(n, character=1)
    variants = {
        "sracomp 0.1 order": build(n, types=(0x21, 0x02)),
        "MVN order": mvn,
        "old MVN header": build(n, legacy=True),
        # per frame, the other suit's 02, 20, 21 and then ours, as two MVN streams interleave
        "two characters": [
            d for k in range(n) for d in bob[3 * k : 3 * k + 3] + mvn[3 * k : 3 * k + 3]
        ],
        "with 25 and 22": build(n, types=(0x02, 0x20, 0x21, 0x22, 0x25)),
        "with garbage": interleave(mvn, garbage),
    }

    def decode_only(ds: list[bytes]) -> None:
        re = Reassembler()
        for d in ds:
            decode_datagram(d, re)

    rows = []
    for name, datagrams in variants.items():
        rx = run_receiver(datagrams)
        st = rx.stats
        rows.append(
            {
                "variant": name,
                "frames_sent": n,
                "datagrams": len(datagrams),
                "datagrams_per_s": best_rate(run_receiver, datagrams, args.repeat),
                "samples_queued": st.samples,
                "with_own_velocity": st.paired,
                "unpaired": st.unpaired,
                "dropped": dict(st.dropped) | {"duplicates": st.duplicates},
                "ignored_types": {f"{k:02X}": v for k, v in st.ignored.items()},
                "other_characters": dict(st.other_characters),
                "character_followed": rx.character,
            }
        )
    decode = best_rate(decode_only, mvn, args.repeat)
    receiver = next(r for r in rows if r["variant"] == "MVN order")["datagrams_per_s"]
    out = {
        "rows": rows,
        "decode_datagrams_per_s": decode,
        "receiver_vs_decode": receiver / decode,
        "full_body_samples_per_s": receiver / 3,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{n} full-body frames per variant (23 segments)")
    head = f"{'variant':20s} {'datagrams/s':>12s} {'queued':>7s} {'with v':>7s}  dropped / other"
    print(head)
    for r in rows:
        dropped = {k: v for k, v in r["dropped"].items() if v}
        extra = []
        if dropped:
            extra.append("dropped " + ", ".join(f"{k} {v}" for k, v in dropped.items()))
        if r["other_characters"]:
            extra.append(
                f"following character {r['character_followed']}, other characters' messages "
                + ", ".join(f"{c}: {v}" for c, v in r["other_characters"].items())
            )
        if r["ignored_types"]:
            extra.append("ignored " + ", ".join(f"{k}: {v}" for k, v in r["ignored_types"].items()))
        print(
            f"{r['variant']:20s} {r['datagrams_per_s']:12.0f} {r['samples_queued']:7d} "
            f"{r['with_own_velocity']:7d}  {'; '.join(extra) or '-'}"
        )
    print(f"bare decoder (MVN order)  {decode:10.0f} datagrams/s")
    print(f"receiver / decode         {out['receiver_vs_decode']:10.2f}")
    print(f"full-body samples/s       {out['full_body_samples_per_s']:10.0f} (MVN streams 60-240)")


if __name__ == "__main__":
    main()
