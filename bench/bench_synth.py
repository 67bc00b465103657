"""Design-pipeline benchmark: synth seconds per family and the whole scripts/design-controllers.sh.

Each family's ``synth`` runs as the script runs it (a fresh process: imports, D-K, reduction,
analyses, degradation curve, plots, report) on the shipped design model, into a temp dir; wall
and CPU seconds are printed with the in-process design time the report states.  ``--script``
also times ``scripts/design-controllers.sh --out TMP`` (setup check, λ_ref map, three synths).
Issue 21 targets: synth <= 10 s per family, the script <= 45 s on the 2-core machine.

    python bench/bench_synth.py [--script] [--family 1600 ...]

Wall time depends on the machine's load (2 cores shared): read the CPU seconds beside it.
"""

import argparse
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "src/lambda_model/config/design_models"
ARGS = [
    "--cmd-min",
    "0.0",
    "--cmd-max",
    "0.2",
    "--rate-limit",
    "1.0",
    "--reference-map",
    "lambda_ref_map_cat3176b.yaml",
]


def _timed(cmd):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed:\n{r.stderr[-2000:]}")
    return wall, cpu, r.stdout


def synth_family(fam: str, tmp: Path) -> tuple[float, float, float, str]:
    """Run one family's synth as the design script does; return (wall s, CPU s, in-process design s, order)."""
    out = Path(tmp) / f"mu_controller_{fam}.yaml"
    cmd = [sys.executable, "-m", "lambda_mu_controller.synth_cli", str(MODELS / f"design_model_{fam}.yaml")]
    wall, cpu, stdout = _timed([*cmd, "-o", str(out), *ARGS])
    m = re.search(r"; ([0-9.]+) s; wrote", stdout)
    order = re.search(r"order (\d+);", stdout)
    return wall, cpu, float(m.group(1)) if m else float("nan"), order.group(1) if order else "?"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", action="append", choices=("1600", "1500", "propeller"))
    ap.add_argument("--script", action="store_true", help="also time scripts/design-controllers.sh")
    a = ap.parse_args()
    families = a.family or ["1600", "1500", "propeller"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for fam in families:
            wall, cpu, design, order = synth_family(fam, Path(tmp))
            rows.append((f"synth {fam}", wall, cpu, design, order))
            print(f"synth {fam}: {wall:.1f} s wall, {cpu:.1f} s CPU (design {design:.1f} s)", flush=True)
        if a.script:
            wall, cpu, _ = _timed(
                ["bash", str(ROOT / "scripts/design-controllers.sh"), "--out", str(Path(tmp) / "script")]
            )
            rows.append(("design-controllers.sh", wall, cpu, float("nan"), "-"))
    print("\nstep | wall [s] | CPU [s] | in-process design [s] | controller order | target")
    for name, wall, cpu, design, order in rows:
        target = "<= 45 s" if name.startswith("design") else "<= 10 s"
        print(f"{name} | {wall:.1f} | {cpu:.1f} | {design:.1f} | {order} | {target}")


if __name__ == "__main__":
    main()
