"""`hapticbed sweep` and `hapticbed zwidth`: parameter grids and Z-width maps on Dask.

Both validate everything before running (bad input: one line, exit 2, nothing written), keep
every finished trial in DIR/trials.jsonl (resumable, see hapticbed.sweep) and print how many
trials were computed and reused.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import click

from hapticbed import scenario as scn


def fail(message: str) -> None:
    """The CLI's one-line bad-input exit (imported late: hapticbed.cli imports this module)."""
    from hapticbed.cli import fail as _fail

    _fail(message)


def _range(text: str, what: str) -> tuple[float, float, int]:
    try:
        lo, hi, n = text.split(":")
        lo_f, hi_f, n_i = float(lo), float(hi), int(n)
    except ValueError:
        fail(f"{what} {text!r}: expected LO:HI:N, e.g. 0:20:5")
    if n_i < 1 or not (math.isfinite(lo_f) and math.isfinite(hi_f)):
        fail(f"{what} {text!r}: expected finite LO, HI and N >= 1")
    return lo_f, hi_f, n_i


def _load(path: str, sets: tuple[str, ...]) -> scn.Scenario:
    try:
        return scn.load(path, list(sets))
    except scn.ScenarioError as exc:
        fail(str(exc))


def _executor(workers: int | None, scheduler: str | None):
    from hapticbed import sweep

    return sweep.Executor(workers=workers, scheduler=scheduler)


_common = [
    click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="Override a scenario field."),
    click.option("--workers", type=click.IntRange(min=0), default=None,
                 help="Local Dask worker processes (default: cores; 0: in this process)."),
    click.option("--scheduler", default=None, metavar="tcp://HOST:PORT",
                 help="Run on an existing dask.distributed scheduler instead."),
    click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False)),
]


def _opts(f):
    for o in reversed(_common):
        f = o(f)
    return f


@click.command()
@click.argument("scenario_file", type=click.Path(dir_okay=False))
@click.option("--param", "params", multiple=True, required=True, metavar="KEY=LO:HI:N|KEY=v1,v2",
              help="A swept field: N evenly spaced values or a list (repeatable: the grid).")
@_opts
def sweep(scenario_file, params, sets, workers, scheduler, out_dir) -> None:
    """Run the grid of --param values: DIR/results.csv, .parquet, summary.json."""
    from hapticbed import sweep as sw

    s = _load(scenario_file, sets)
    try:
        parsed = [sw.parse_param(p) for p in params]
    except scn.ScenarioError as exc:
        fail(str(exc))
    overrides = sw.grid(parsed)
    base = s.to_dict()
    for ov in overrides:  # validate every trial before anything is written
        try:
            sw.trial_scenario(base, ov)
        except scn.ScenarioError as exc:
            fail(f"{scenario_file}: {str(exc).split(': ', 1)[-1]}")
    out = Path(out_dir)
    store = sw.Store(out / "trials.jsonl")
    old_keys = set(store.rows)
    before = sum(1 for ov in overrides if sw.trial_key(sw.trial_scenario(base, ov)) in old_keys)
    click.echo(f"{s.name}: {len(overrides)} trials, {before} already done, computing {len(overrides) - before}")
    t_start = time.perf_counter()
    with _executor(workers, scheduler) as ex:
        t0 = time.perf_counter()  # throughput excludes starting the cluster
        rows = sw.run_many(base, overrides, store, ex, sw.Progress(len(overrides)))
        wall = time.perf_counter() - t0
    startup = t0 - t_start
    store.close()
    keys = [k for k, _ in parsed]
    df = sw.table(rows, keys)
    df.to_csv(out / "results.csv", index=False)
    df.to_parquet(out / "results.parquet", index=False)
    computed = len(overrides) - before
    steps = sum(r["physics_steps"] for r in rows)
    trial_time = sum(r["wall_time_s"] for r in rows)
    summary = {
        "scenario": s.name, "params": {k: v for k, v in parsed}, "trials": len(rows),
        "computed_now": computed, "reused": before,
        "status": {st: int((df["status"] == st).sum()) for st in ("ok", "diverged", "error")},
        "verdicts": df["stability_verdict"].value_counts(dropna=False).to_dict()
        if "stability_verdict" in df else {},
        "sweep_wall_time_s": wall, "executor_startup_s": startup,
        "workers": workers, "scheduler": scheduler,
        "trials_per_s": computed / wall if wall > 0 and computed else None,
        "physics_steps_per_s_in_trials": steps / trial_time if trial_time > 0 else None,
    }
    if computed and wall > 0:  # sweep physics throughput against bare mj_step, same model, here
        fresh = {r["key"]: r for r in rows if r["key"] not in old_keys}
        steps_now = sum(r["physics_steps"] for r in fresh.values())
        bare = sw.bare_step_rate(base)
        summary["bare_mj_step_steps_per_s"] = bare
        summary["sweep_physics_steps_per_s"] = steps_now / wall
        summary["sweep_to_bare_mj_step_ratio"] = steps_now / wall / bare
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    click.echo(f"done: {computed} computed, {before} reused in {wall:.1f} s (+{startup:.1f} s start-up); "
               f"status {summary['status']}; verdicts {summary['verdicts']}")
    if summary.get("sweep_to_bare_mj_step_ratio"):
        click.echo(f"throughput: {summary['trials_per_s']:.2f} trials/s, "
                   f"{summary['sweep_physics_steps_per_s']:,.0f} physics steps/s = "
                   f"{summary['sweep_to_bare_mj_step_ratio']:.3f} x bare mj_step "
                   f"({summary['bare_mj_step_steps_per_s']:,.0f} steps/s)")
    for f in ("results.csv", "results.parquet", "summary.json", "trials.jsonl"):
        click.echo(f"wrote {out / f}")


@click.command()
@click.argument("scenario_file", type=click.Path(dir_okay=False))
@click.option("--damping", required=True, metavar="LO:HI:N", help="Virtual damping values B (N s/m).")
@click.option("--vary", "vary", default=None, metavar="KEY=v1,v2,...",
              help="One family of boundary curves per value, drawn on one plot.")
@click.option("--stiffness", "k_range", default=None, metavar="LO:HI",
              help="Bisection bracket for K (default: 0.55x..2.1x the exact boundary, or 300..3e5 N/m).")
@click.option("--max-trials", default=12, show_default=True, type=click.IntRange(3, 40),
              help="Trials per boundary point (2 bracket ends, then bisection).")
@click.option("--no-record", is_flag=True, help="Skip the Rerun recording of the boundary trials.")
@_opts
def zwidth(scenario_file, damping, vary, k_range, max_trials, no_record, sets, workers, scheduler,
           out_dir) -> None:
    """Z-width map: largest stable K for each B. DIR/zwidth.csv, zwidth.png, zwidth.rrd."""
    from hapticbed import sweep as sw
    from hapticbed.analysis import zwidth as zw

    s = _load(scenario_file, sets)
    lo, hi, n = _range(damping, "--damping")
    dampings = [float(v) for v in __import__("numpy").linspace(lo, hi, n)]
    kr = None
    if k_range is not None:
        try:
            a, b = (float(v) for v in k_range.split(":"))
        except ValueError:
            fail(f"--stiffness {k_range!r}: expected LO:HI in N/m, e.g. 500:50000")
        if not 0 < a < b:
            fail(f"--stiffness {k_range!r}: expected 0 < LO < HI")
        kr = (a, b)
    vary_key, families = None, [{}]
    if vary:
        try:
            vary_key, values = sw.parse_param(vary)
        except scn.ScenarioError as exc:
            fail(str(exc).replace("--param", "--vary"))
        families = [{vary_key: v} for v in values]
    base = s.to_dict()
    try:
        for fam in families:
            sf = sw.trial_scenario(base, fam)
            zw.excite(sf, 1000.0, dampings[0])
            for b in dampings:
                sw.trial_scenario(base, {**fam, **zw.excite(sf, 1000.0, b)})
    except scn.ScenarioError as exc:
        fail(f"{scenario_file}: {str(exc).split(': ', 1)[-1]}")
    out = Path(out_dir)
    store = sw.Store(out / "trials.jsonl")
    npts = len(families) * len(dampings)
    click.echo(f"{s.name}: Z-width at {len(dampings)} dampings x {len(families)} families, "
               f"<= {max_trials} trials per point")
    t0 = time.perf_counter()
    with _executor(workers, scheduler) as ex:
        pts = zw.run(s, dampings, families, store, ex, kr, max_trials,
                     sw.Progress(npts * max_trials, "bisection trials (upper bound)"))
    store.close()
    df = zw.table(pts, vary_key)
    df.to_csv(out / "zwidth.csv", index=False)
    zw.plot(df, vary_key, out / "zwidth.png", f"Z-width: {s.name}",
            zw.dense_bounds(s, families, min(dampings), max(dampings)))
    wrote = ["zwidth.csv", "zwidth.png"]
    if not no_record:
        zw.record_boundary(s, pts, out / "zwidth.rrd", vary_key)
        wrote.append("zwidth.rrd")
    wrote.append("trials.jsonl")
    click.echo(f"done in {time.perf_counter() - t0:.1f} s; trials per point: "
               f"{', '.join(str(len(p.trials)) for p in pts)}")
    cols = [c for c in (vary_key, "damping_n_s_per_m", "max_stable_stiffness_n_per_m", "trials",
                        "analytic_max_stiffness_n_per_m", "passivity_max_stiffness_n_per_m",
                        "relative_error") if c]
    click.echo(df[cols].to_string(index=False, float_format=lambda v: f"{v:.6g}"))
    for f in wrote:
        click.echo(f"wrote {out / f}")
