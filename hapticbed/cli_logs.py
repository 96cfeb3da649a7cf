"""`hapticbed inspect RUN.rrd` and `hapticbed rerun RUN.rrd`: a recording alone is enough.

inspect: what the recording holds (entities, time range, rate, the scenario and versions it came
from), the metrics recomputed from its /raw series next to the stored ones (exit 1 if any
differs), and `--export csv|parquet` of the series via the Rerun SDK's dataframe reader.
rerun: run the stored scenario again and report whether the metrics match (exit 1 if not).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click


def _open(path: str):
    from hapticbed import logs
    from hapticbed.cli import fail

    try:
        return logs.Recording(path)
    except logs.LogError as exc:
        fail(str(exc))


def _comparison(left: dict[str, Any], right: dict[str, Any], lname: str, rname: str) -> tuple[str, list[str]]:
    from hapticbed import logs
    from hapticbed.cli import format_value
    from hapticbed.expect import TIMING_NAMES

    diff = logs.compare(left, right)
    keys = list(dict.fromkeys([*right, *left]))
    w = max(len(k) for k in keys)
    lines = [f"  {'metric':<{w}}  {lname:>14}  {rname:>14}"]
    for k in keys:
        mark = "  DIFFERS" if k in diff else "  (wall clock: not compared)" if k in TIMING_NAMES else ""
        lines.append(f"  {k:<{w}}  {format_value(left.get(k)):>14}  {format_value(right.get(k)):>14}{mark}")
    return "\n".join(lines), diff


@click.command()
@click.argument("rrd", type=click.Path(dir_okay=False))
@click.option("--export", "fmt", type=click.Choice(["csv", "parquet"]),
              help="Write the recorded series as a table (one row per servo tick).")
@click.option("--out", "out_file", type=click.Path(dir_okay=False),
              help="Export file (default: RUN.csv / RUN.parquet beside the recording).")
@click.option("--no-raw", is_flag=True, help="Export only the named series, not the /raw arrays.")
def inspect(rrd: str, fmt: str | None, out_file: str | None, no_raw: bool) -> None:
    """Show what RRD holds and recompute its metrics from the recorded series."""
    rec = _open(rrd)
    s = rec.scenario_dict
    versions = rec.meta("versions") or {}
    t0, t1, rate = rec.time_range()
    click.echo(f"recording  {rec.path}  (application {rec.entry.application_id}, id {rec.entry.recording_id})")
    desc = (s.get("description") or "").splitlines()
    click.echo(f"scenario   {s['name']}: {s['device'].get('model')} device, environment "
               f"{s['environment'].get('type')}, seed {s.get('seed')}, {s.get('duration_s'):g} s"
               + (f"\n           {desc[0]}" if desc else ""))
    click.echo("versions   " + ", ".join(f"{k} {v}" for k, v in versions.items()))
    click.echo(f"timeline   sim: {t0:g} .. {t1:g} s, {len(rec.times_s)} ticks at {rate:.6g} Hz")
    ents = rec.entities
    click.echo(f"entities   {len(ents)}")
    w = max(len(e) for e in ents)
    for e, (rows, static) in sorted(ents.items()):
        click.echo(f"  {e:<{w}}  {'static' if static else f'{rows} rows'}")
    if rec.has_raw:
        try:
            again = rec.recompute_metrics()
        except Exception as exc:  # e.g. a plug-in block of the scenario is not installed
            from hapticbed.cli import fail

            fail(f"{rrd}: cannot rebuild the run's blocks from /meta/scenario: {exc}")
        table, diff = _comparison(again, rec.stored_metrics or {}, "recomputed", "stored")
        click.echo("metrics    recomputed from the /raw series vs. the run's own (/meta/metrics)")
        click.echo(table)
        click.echo(f"metrics {'DIFFER: ' + ', '.join(diff) if diff else 'identical to the run'}")
    else:
        diff = []
        click.echo("metrics    (no /raw series in this recording: not recomputable)")
    if fmt:
        out = Path(out_file) if out_file else Path(rrd).with_suffix(f".{fmt}")
        rec.export(out, fmt, raw=not no_raw)
        click.echo(f"wrote {out}")
    sys.exit(1 if diff else 0)


@click.command()
@click.argument("rrd", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", type=click.Path(file_okay=False),
              help="Also write the new run's .json/.rrd into DIR.")
def rerun(rrd: str, out_dir: str | None) -> None:
    """Run the scenario stored in RRD again and report whether the metrics match."""
    from hapticbed import logs, output, record
    from hapticbed import scenario as scn
    from hapticbed.cli import fail
    from hapticbed.loop import Loop
    from hapticbed.registry import ConfigError

    rec = _open(rrd)
    try:
        s = rec.scenario()
        loop = Loop(s)
    except (scn.ScenarioError, ConfigError) as exc:
        fail(f"{rrd}: the stored scenario does not build here: {exc}")
    then, now = rec.meta("versions") or {}, record.versions()
    changed = {k: (then.get(k), v) for k, v in now.items() if then.get(k) != v}
    for k, (a, b) in changed.items():
        click.echo(f"note: {k} {a} when recorded, {b} now")
    run_meta = rec.meta("run") or {}
    if run_meta.get("interactive"):
        from hapticbed import interact

        click.echo("interactive run: replaying its recorded perturbation (perturb_* channels), unpaced")
        res = interact.replay(s, rec.result().channels)
    else:
        res = loop.run()
    if out_dir:
        for p in output.save(res, out_dir, recording=s.record.enabled).values():
            click.echo(f"wrote {p}")
    table, diff = _comparison(logs.plain(res.metrics), rec.stored_metrics or {}, "re-run", "recorded")
    click.echo(f"{s.name}: re-ran {len(res.t)} ticks")
    click.echo(table)
    click.echo(f"metrics {'DIFFER: ' + ', '.join(diff) if diff else 'match the recording'}")
    if diff:
        click.echo(json.dumps({k: [logs.plain(res.metrics).get(k), (rec.stored_metrics or {}).get(k)]
                               for k in diff}), err=True)
    sys.exit(1 if diff else 0)
