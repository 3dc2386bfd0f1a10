"""Soak of the lockstep protocol under loss (`make soak`): 13 s walks with a 50 N push, one after
the other, in a namespace with random loss (default 5 %), for `--minutes` (default 10). Every run
must complete (exit 0) with the trajectory of the run without loss (same final state digest).
Prints one line per run and a summary; exit status 1 on any deadlock, fall or divergence.
Needs root (ip netns, nft); udpm port 7620 inside its own namespace.
"""

from __future__ import annotations

import argparse
import sys
import time

import netns
import test_network as tn


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--loss", type=float, default=5.0, help="random loss [%%]")
    args = ap.parse_args()
    if not netns.is_root():
        print("soak: needs root (ip netns, nft)", file=sys.stderr)
        return 1
    rc, err, _, _ = tn.walk(None, 7620)
    if rc != 0:
        print(f"soak: the run without loss failed:\n{err}", file=sys.stderr)
        return 1
    ref = tn.digest(err)
    t_end = time.monotonic() + 60.0 * args.minutes
    runs, failures, dropped = 0, 0, 0
    while time.monotonic() < t_end:
        t0 = time.monotonic()
        try:
            rc, err, sim_err, n = tn.walk(args.loss, 7620)
            ok = rc == 0 and "13001 ticks" in err and tn.digest(err) == ref
        except Exception as e:  # noqa: BLE001 - a timeout (deadlock) is a failure, reported
            ok, n, err = False, 0, f"{type(e).__name__}: {e}"
        runs += 1
        dropped += n
        failures += 0 if ok else 1
        print(f"run {runs}: {'ok' if ok else 'FAILED'} in {time.monotonic() - t0:.1f} s, {n} packets dropped"
              + ("" if ok else f"\n{err}"), flush=True)
    print(f"soak: {runs} runs at {args.loss} % loss in {args.minutes} min, {failures} failed (deadlock, fall or "
          f"other trajectory), {dropped} packets dropped")
    return 1 if failures or runs == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
