"""Reports of a study file's results: JSON, CSV and matplotlib figures.

Written into ``<out_dir>/report/``:

- ``results.json``: per case and analysis the inputs, outputs (SI), failures,
  trial counts, and the method's statistics (sampled: mean, SD, 5/95 %
  bounds per point; AMV: quantiles, mean-value quantiles, importance factors).
- ``bounds.csv``: one row per case, analysis, output and point.
- ``importance.csv``: AMV importance factors per case, output point and input.
- ``amv_vs_sampled.csv``: for a case with both an AMV and a sampled (MC/LHS)
  analysis, AMV's quantile against the sample quantile at each AMV level and
  output point (``results.json`` keeps the largest difference per output).
- ``correlations.csv``: sampled studies, cycle-averaged input-output
  correlation coefficient per case, output and input.
- ``t_tests.csv``: when ``report.compare`` names two cases, Welch t-tests
  between them per output point of every sampled analysis.
- ``doe.csv``: full-factorial designs, every run's factors and outputs.
- ``bounds_<case>.png`` (figure 4.3/4.5 style: mean and 5-95 % bounds of every
  output over its points, Monte Carlo band and AMV markers) and
  ``importance_<case>_<output>.png`` (figure 4.4/4.6 style: importance-factor
  bars of the largest inputs at each output point).
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .statistics import correlations, cycle_average, drop_failed, summarize, welch_t_test
from .studyfile import CaseResult, StudyFile

__all__ = ["write_report", "split_outputs"]


def split_outputs(names: Sequence[str], lengths: Sequence[int], n_points: int) -> list[tuple[str, slice]]:
    """Column slices of each named output in a result row (one unnamed output when unknown)."""
    if names and sum(lengths) == n_points:
        out, start = [], 0
        for n, k in zip(names, lengths):
            out.append((n, slice(start, start + k)))
            start += k
        return out
    return [("y", slice(0, n_points))]


def _layout(study: StudyFile, r: CaseResult) -> list[tuple[str, slice]]:
    case = next(c for c in study.cases if c.name == r.case)
    lengths = study.report.get("output_lengths", {}).get(r.case) if isinstance(
        study.report.get("output_lengths"), dict) else None
    names = list(case.outputs)
    n_points = r.y.shape[1]
    if names and lengths is None and n_points % len(names) == 0:
        lengths = [n_points // len(names)] * len(names)
    return split_outputs(names, lengths or [], n_points)


def _list(a) -> list:
    return np.asarray(a, dtype=np.float64).tolist()


def write_report(study: StudyFile, results: Sequence[CaseResult], out_dir: str | os.PathLike, *,
                 figures: bool = True) -> Path:
    """Write the report files; returns the path of ``results.json``."""
    rep = Path(out_dir) / "report"
    rep.mkdir(parents=True, exist_ok=True)
    doc: dict = {"study": study.name, "description": study.description, "inputs": list(study.names),
                 "targets": list(study.targets), "results": []}
    bounds_rows, imp_rows, corr_rows, doe_rows = [], [], [], []
    for r in results:
        entry = {"case": r.case, "analysis": r.analysis, "method": r.method, "revision": r.revision,
                 "n_trials": int(r.x.shape[0]), "n_failed": len(r.failures), "n_dispatched": r.n_dispatched,
                 "failures": [dict(f) for f in r.failures], "x": _list(r.x),
                 "y": [[None if not np.isfinite(v) else float(v) for v in row] for row in r.y]}
        layout = _layout(study, r)
        entry["outputs"] = {name: [sl.start, sl.stop] for name, sl in layout}
        if r.method in ("mc", "lhs"):
            x, y = drop_failed(r.x, r.y)
            if y.shape[0] >= 3:
                s = summarize(y)
                entry["summary"] = {"mean": _list(s.mean), "sd": _list(s.sd), "lower": _list(s.lower),
                                    "upper": _list(s.upper), "levels": list(s.levels), "n_ok": s.n_trials}
                rr = correlations(x, y)
                for name, sl in layout:
                    avg = cycle_average(rr[sl])
                    for k, inp in enumerate(study.names):
                        corr_rows.append([r.case, r.analysis, name, inp, f"{avg[k]:.6g}"])
                for name, sl in layout:
                    for j in range(sl.start, sl.stop):
                        bounds_rows.append([r.case, r.analysis, name, j - sl.start, repr(float(s.mean[j])),
                                            repr(float(s.sd[j])), repr(float(s.lower[j])), repr(float(s.upper[j]))])
        elif r.method == "amv" and r.amv is not None:
            a = r.amv
            entry["amv"] = {"levels": _list(a.levels), "quantiles": _list(a.quantiles),
                            "mv_quantiles": _list(a.mv_quantiles), "y_mean": _list(a.y_mean),
                            "importance_factors": _list(a.importance_factors), "n_trials": int(a.n_trials)}
            for name, sl in layout:
                for j in range(sl.start, sl.stop):
                    bounds_rows.append([r.case, r.analysis, name, j - sl.start, repr(float(a.y_mean[j])), "",
                                        repr(float(a.quantiles[0, j])), repr(float(a.quantiles[-1, j]))])
                    for k, inp in enumerate(study.names):
                        imp_rows.append([r.case, r.analysis, name, j - sl.start, inp,
                                         f"{a.importance_factors[j, k]:.6g}"])
        elif r.method == "full_factorial":
            for i in range(r.x.shape[0]):
                doe_rows.append([r.case, r.analysis, *[repr(float(v)) for v in r.x[i]],
                                 *[repr(float(v)) for v in r.y[i]]])
        doc["results"].append(entry)

    compare = study.report.get("compare")
    t_rows = []
    if isinstance(compare, Sequence) and len(compare) == 2:
        by = {(r.case, r.analysis): r for r in results}
        for a in study.analyses:
            ra, rb = by.get((compare[0], a["name"])), by.get((compare[1], a["name"]))
            if ra is None or rb is None or a["method"] not in ("mc", "lhs"):
                continue
            _, ya = drop_failed(ra.x, ra.y)
            _, yb = drop_failed(rb.x, rb.y)
            if ya.shape[0] < 2 or yb.shape[0] < 2:
                continue
            w = welch_t_test(ya, yb)
            for name, sl in _layout(study, ra):
                for j in range(sl.start, sl.stop):
                    t_rows.append([a["name"], name, j - sl.start, f"{w.t[j]:.6g}", f"{w.df[j]:.6g}",
                                   f"{w.p_value[j]:.6g}", repr(float(w.mean_difference[j]))])
        doc["t_tests"] = {"between": list(compare), "rows": t_rows}

    # AMV against the sampled analysis of the same case, level by level (the seed's check of AMV)
    cmp_rows, worst = [], {}
    for ra in results:
        if ra.method != "amv" or ra.amv is None:
            continue
        for rs in results:
            if rs.case != ra.case or rs.method not in ("mc", "lhs"):
                continue
            _, ys = drop_failed(rs.x, rs.y)
            if ys.shape[0] < 3:
                continue
            for li, level in enumerate(ra.amv.levels):
                sampled_q = np.quantile(ys, level, axis=0)
                for name, sl in _layout(study, ra):
                    for j in range(sl.start, sl.stop):
                        diff = float(ra.amv.quantiles[li, j] - sampled_q[j])
                        cmp_rows.append([ra.case, name, j - sl.start, f"{level:g}", rs.analysis, ys.shape[0],
                                         ra.analysis, int(ra.amv.n_trials), repr(float(sampled_q[j])),
                                         repr(float(ra.amv.quantiles[li, j])), repr(diff)])
                        if np.isfinite(diff):
                            key = f"{ra.case}/{name}"
                            worst[key] = max(worst.get(key, 0.0), abs(diff))
    if cmp_rows:
        doc["amv_vs_sampled"] = {"max_abs_difference": worst}

    def write_csv(name, header, rows):
        if rows:
            with open(rep / name, "w", newline="") as fh:
                wr = csv.writer(fh)
                wr.writerow(header)
                wr.writerows(rows)

    write_csv("bounds.csv", ["case", "analysis", "output", "point", "mean", "sd", "lower", "upper"], bounds_rows)
    write_csv("importance.csv", ["case", "analysis", "output", "point", "input", "importance_factor"], imp_rows)
    write_csv("correlations.csv", ["case", "analysis", "output", "input", "cycle_average_r"], corr_rows)
    write_csv("amv_vs_sampled.csv", ["case", "output", "point", "level", "sampled_analysis", "sampled_trials",
                                     "amv_analysis", "amv_trials", "sampled_quantile", "amv_quantile",
                                     "difference"], cmp_rows)
    write_csv("t_tests.csv", ["analysis", "output", "point", "t", "df", "p_value", "mean_difference"], t_rows)
    if doe_rows:
        c0 = next(r for r in results if r.method == "full_factorial")
        write_csv("doe.csv", ["case", "analysis", *study.names, *[f"y{j}" for j in range(c0.y.shape[1])]], doe_rows)
    path = rep / "results.json"
    path.write_text(json.dumps(doc, indent=1))
    if figures:
        _figures(study, results, rep)
    return path


#: Plot units (the biomechanics literature's) for output names ending in an SI unit.
_DISPLAY_UNITS = {"_m": (1e3, "mm"), "_rad": (180.0 / np.pi, "deg"), "_n": (1.0, "N"), "_m2": (1e6, "mm^2"),
                  "_pa": (1e-6, "MPa")}
_LOADS = {"ie_torque": ("applied I-E torque", "N m"), "vv_torque": ("applied V-V torque", "N m"),
          "ap_force": ("applied A-P force", "N")}


def _display_scale(name: str) -> tuple[float, str]:
    """Factor and unit to plot an output named ``..._<si unit>`` in (1 and the suffix otherwise)."""
    for suffix, scaled in _DISPLAY_UNITS.items():
        if name.endswith(suffix):
            return scaled
    return 1.0, name.rsplit("_", 1)[-1] if "_" in name else "value"


def _point_axis(case, n_points: int) -> tuple[np.ndarray, str, str]:
    """x values, label and unit of an output's points: the applied loads of a one-test laxity case,
    the flexion angles of a squat (point numbers, "output point" and "" otherwise)."""
    protocol = case.protocol if isinstance(case.protocol, Mapping) else {}
    if protocol.get("type") == "pf_squat":
        from knee_solver.core.trials import PF_SQUAT_FLEXION_DEG

        flexion = np.asarray(protocol.get("flexion_deg", PF_SQUAT_FLEXION_DEG), dtype=float)
        if flexion.size == n_points:
            return flexion, "knee flexion [deg]", "deg"
    laxity = protocol.get("laxity") if protocol.get("type") == "laxity" else None
    tests = laxity.get("tests") if isinstance(laxity, Mapping) else None
    angles = laxity.get("flexion_deg", laxity.get("flexion_rad", [])) if isinstance(laxity, Mapping) else []
    if isinstance(tests, list) and len(tests) == 1 and isinstance(tests[0], Mapping) and len(angles) == 1:
        loads = np.asarray(tests[0].get("loads", []), dtype=float)
        if loads.size == n_points and tests[0].get("load_kind") in _LOADS:
            quantity, unit = _LOADS[tests[0]["load_kind"]]
            return loads, f"{quantity} [{unit}]", unit
    return np.arange(n_points, dtype=float), "output point", ""


def _figures(study: StudyFile, results: Sequence[CaseResult], rep: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for case in study.cases:
        rs = [r for r in results if r.case == case.name]
        sampled = [r for r in rs if r.method in ("mc", "lhs")]
        amvs = [r for r in rs if r.method == "amv" and r.amv is not None]
        if not sampled and not amvs:
            continue
        layout = _layout(study, (sampled or amvs)[0])
        fig, axes = plt.subplots(1, len(layout), figsize=(4.2 * len(layout), 3.4), squeeze=False)
        for ax, (name, sl) in zip(axes[0], layout):
            pts, x_label, _ = _point_axis(case, sl.stop - sl.start)
            k, unit = _display_scale(name)
            for r in sampled:
                _, y = drop_failed(r.x, r.y)
                if y.shape[0] < 3:
                    continue
                s = summarize(y)
                ax.fill_between(pts, k * s.lower[sl], k * s.upper[sl], alpha=0.25, label=f"{r.analysis} 5-95 %")
                ax.plot(pts, k * s.mean[sl], "-", label=f"{r.analysis} mean")
            for r in amvs:
                ax.plot(pts, k * r.amv.y_mean[sl], "k:", label=f"{r.analysis} deterministic")
                for li, p in enumerate(r.amv.levels):
                    ax.plot(pts, k * r.amv.quantiles[li, sl], "o--", ms=4, label=f"{r.analysis} {100 * p:g} %")
            ax.set_title(name)
            ax.set_xlabel(x_label)
            ax.set_ylabel(unit)
        axes[0][0].legend(fontsize=7)
        fig.suptitle(f"{study.name}: {case.name}")
        fig.tight_layout()
        fig.savefig(rep / f"bounds_{case.name}.png", dpi=110)
        plt.close(fig)
        for r in amvs:
            for name, sl in layout:
                imp = r.amv.importance_factors[sl]
                n_pts = imp.shape[0]
                top = np.argsort(-imp.max(axis=0))[:10]
                fig, ax = plt.subplots(figsize=(6.5, 3.4))
                width = 0.8 / n_pts
                loads, _, load_unit = _point_axis(case, n_pts)
                for j in range(n_pts):
                    label = f"{loads[j]:g} {load_unit}" if load_unit else f"point {j}"
                    ax.bar(np.arange(top.size) + j * width, imp[j, top], width, label=label)
                ax.set_xticks(np.arange(top.size) + 0.4 - width / 2)
                ax.set_xticklabels([study.names[k] for k in top], rotation=45, ha="right", fontsize=7)
                ax.set_ylabel("importance factor")
                ax.set_title(f"{case.name}: {name} ({r.analysis})")
                ax.legend(fontsize=7)
                fig.tight_layout()
                fig.savefig(rep / f"importance_{case.name}_{name}.png", dpi=110)
                plt.close(fig)
