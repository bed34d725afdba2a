"""Command line: run a study file locally (process pool, no ROS).

    python -m probabilistic.core.cli run <study.yaml | bundled name> --out DIR [--workers N]
    python -m probabilistic.core.cli check <study.yaml>

Rerunning with the same ``--out`` resumes (only missing trials run). Writes
``DIR/trials.jsonl`` (the result store), ``DIR/provenance.json`` (study file,
revisions, seeds, git revision, and every run into the directory with its wall time)
and ``DIR/report/`` (see ``report``).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

from knee_solver.revision import git_revision
from knee_solver.workers import process_pool

from .study import StudyInterrupted

__all__ = ["git_revision", "main", "run_file", "write_provenance"]


def _previous_runs(path: Path) -> list[dict]:
    """The ``runs`` of an earlier ``provenance.json`` in the output directory (a file from before the
    run history: its one run; unreadable or absent: none)."""
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    if not isinstance(old, dict):
        return []
    if isinstance(old.get("runs"), list):
        return [r for r in old["runs"] if isinstance(r, dict)]
    if "wall_time_s" in old:
        return [{k: old.get(k) for k in ("git_revision", "dispatcher", "wall_time_s")}]
    return []


def write_provenance(study, source_path: str | Path, out_dir: Path, results, *, wall_time_s: float,
                     dispatcher: str, revision: str | None = None) -> Path:
    """Write ``out_dir/provenance.json``: the study, revisions, analyses, per-case trial counts, and
    ``runs``, every run into this directory oldest first (its git revision, dispatcher, wall time
    and trials dispatched), so a resumed study keeps the times of the runs before it.
    ``wall_time_s`` is this run's, ``total_wall_time_s`` the sum over ``runs``; ``revision`` is the
    :func:`git_revision` taken when the run started (default: now)."""
    from .studyfile import case_model

    out_dir.mkdir(parents=True, exist_ok=True)
    src = Path(source_path)
    if src.is_file():
        shutil.copyfile(src, out_dir / "study.yaml")
    path = out_dir / "provenance.json"
    revision = git_revision() if revision is None else revision
    runs = _previous_runs(path) + [{"git_revision": revision, "dispatcher": dispatcher,
                                    "wall_time_s": wall_time_s,
                                    "trials_dispatched": int(sum(r.n_dispatched for r in results))}]
    prov = {"study": study.name, "source": str(source_path), "git_revision": revision,
            "case_revisions": {c.name: case_model(study, c).revision for c in study.cases},
            "analyses": [dict(a) for a in study.analyses], "dispatcher": dispatcher,
            "wall_time_s": wall_time_s,
            "total_wall_time_s": float(sum(float(r.get("wall_time_s") or 0.0) for r in runs)),
            "runs": runs,
            "trials": {f"{r.case}/{r.analysis}": {"n": int(r.x.shape[0]), "failed": len(r.failures),
                                                   "dispatched": r.n_dispatched} for r in results}}
    path.write_text(json.dumps(prov, indent=1))
    return path


def run_file(path: str, out: str, *, workers: int = 1, figures: bool = True, progress=None):
    """Run a study file with a local process pool (``workers`` = 0: inline, this process)."""
    from .report import write_report
    from .studyfile import load_study_file, run_study_file

    study = load_study_file(path)
    revision = git_revision()
    start = time.monotonic()
    if workers > 0:
        with process_pool(workers) as pool:
            results = run_study_file(study, out, dispatcher=pool, max_in_flight=workers, progress=progress)
    else:
        results = run_study_file(study, out, progress=progress)
    wall = time.monotonic() - start
    write_provenance(study, path, Path(out), results, wall_time_s=wall, dispatcher=f"process pool x{workers}",
                     revision=revision)
    report = write_report(study, results, out, figures=figures)
    return study, results, report, wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m probabilistic.core.cli")
    sub = ap.add_subparsers(dest="verb", required=True)
    r = sub.add_parser("run", help="run (or resume) a study file locally")
    r.add_argument("study")
    r.add_argument("--out", required=True, help="output directory (an existing one is resumed)")
    r.add_argument("--workers", type=int, default=1, help="worker processes (0 = inline)")
    r.add_argument("--no-figures", action="store_true")
    c = sub.add_parser("check", help="validate a study file")
    c.add_argument("study")
    args = ap.parse_args(argv)
    from .studyfile import estimate_trials, load_study_file
    try:
        if args.verb == "check":
            s = load_study_file(args.study)
            print(f"{s.name}: {len(s.cases)} case(s), {len(s.names)} input(s), "
                  f"about {estimate_trials(s)} trial(s)")
            return 0

        def progress(done, total, failed):
            print(f"\rtrials {done}/{total} failed {failed}", end="", file=sys.stderr, flush=True)

        study, results, report, wall = run_file(args.study, args.out, workers=args.workers,
                                                figures=not args.no_figures, progress=progress)
    except (ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, StudyInterrupted):
        print("\ninterrupted; rerun the same command to resume", file=sys.stderr)
        return 130
    n = sum(r.x.shape[0] for r in results)
    nf = sum(len(r.failures) for r in results)
    nd = sum(r.n_dispatched for r in results)
    print(f"\n{study.name}: {n} trials ({nd} run now, {nf} failed) in {wall:.1f} s; report {report}")
    return 0 if nf == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
