"""One run of an experiment in a child Python process: a composed graph beside another one.

A composed graph (:func:`lambda_experiments.graph_run.run_composed`) is one Python thread doing
all the nodes' work, so it uses one core.  The runner runs a lock-step experiment's ICE-only
baseline in a child process on a domain of its own while the experiment's graph runs in its own
process: the two graphs share nothing and their figures do not depend on each other (lock-step),
and on a machine with two cores both runs take the time of one.

The child is ``python -m lambda_experiments.child_run JOB RESULT``: ``JOB`` holds the pickled
arguments of :func:`lambda_experiments.runner.run_once`, ``RESULT`` receives the bag directory
and the run's wall time, or the error's text.  Progress lines go to the inherited stderr.
"""

from __future__ import annotations

import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["run_in_child"]


def run_in_child(exp, out_dir: Path, bag_name: str, domain_id: int) -> tuple[Path, float | None]:
    """Run ``runner.run_once(exp, out_dir, bag_name, domain_id)`` in a child process.

    Returns
    -------
    (Path, float or None)
        The bag directory and the run's wall time [s].

    Raises
    ------
    RuntimeError
        With the child's own message if the run failed, or the exit code if the child ended
        without reporting (killed, crashed).
    """
    with tempfile.TemporaryDirectory(prefix="lambda_child_run_") as tmp:
        job, result = Path(tmp) / "job.pickle", Path(tmp) / "result.pickle"
        job.write_bytes(pickle.dumps({"exp": exp, "out": Path(out_dir), "bag": bag_name, "domain": int(domain_id)}))
        code = subprocess.call([sys.executable, "-m", "lambda_experiments.child_run", str(job), str(result)])
        if not result.exists():
            raise RuntimeError(f"{exp.name}: the {bag_name} run's process ended (exit code {code}) without a result")
        kind, value, wall = pickle.loads(result.read_bytes())
    if kind != "ok":
        raise RuntimeError(str(value))
    return Path(value), wall


def main(argv: list[str]) -> int:
    job, result = Path(argv[0]), Path(argv[1])
    args = pickle.loads(job.read_bytes())
    from lambda_experiments import runner

    try:
        bag = runner.run_once(args["exp"], args["out"], args["bag"], args["domain"])
        out = ("ok", str(bag), runner.run_wall_time(bag))
    except Exception as exc:  # reported to the parent, which raises it with the main run's
        out = ("error", str(exc), None)
    result.write_bytes(pickle.dumps(out))
    return 0 if out[0] == "ok" else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
