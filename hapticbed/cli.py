"""The `hapticbed` command line: thin over the library.

Exit codes: 0 when the work completed (an unstable or diverged system is a result), 2 on bad
input (a one-line message naming the file and the field; nothing written).
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from hapticbed import scenario as scn
from hapticbed.registry import BLOCKS, ConfigError


def fail(message: str) -> None:
    click.echo(f"error: {message}", err=True)
    sys.exit(2)


def prepare(path: str, sets: tuple[str, ...] = ()):
    """Load, validate and build a scenario's loop; bad input exits 2 with one line."""
    from hapticbed.loop import Loop

    try:
        s = scn.load(path, list(sets))
        return s, Loop(s)
    except scn.ScenarioError as exc:
        fail(str(exc))
    except ConfigError as exc:
        fail(f"{path}: {exc}")


def format_value(v: object) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def metrics_table(metrics: dict[str, object]) -> str:
    width = max(len(k) for k in metrics)
    return "\n".join(f"  {k:<{width}}  {format_value(v)}" for k, v in metrics.items())


def _progress(label: str):
    if not sys.stderr.isatty():
        return None
    state = {"last": -1}

    def show(done: int, total: int) -> None:
        pct = 100 * done // max(total, 1)
        if pct != state["last"]:
            state["last"] = pct
            click.echo(f"\r{label}: {pct:3d}% ({done}/{total} ticks)", err=True, nl=pct == 100)

    return show


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hapticbed")
def main() -> None:
    """hapticbed: a MuJoCo testbed for haptic devices and rendering algorithms."""


@main.command()
@click.argument("scenario_file", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", default="runs", show_default=True, type=click.Path(file_okay=False),
              help="Folder for <name>.rrd and <name>.json.")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE",
              help="Override a scenario field, e.g. --set servo.rate_hz=500 (repeatable).")
@click.option("--spawn", is_flag=True, help="Open the recording in the Rerun viewer afterwards.")
@click.option("--no-record", is_flag=True, help="Skip the .rrd (metrics JSON only).")
def run(scenario_file: str, out_dir: str, sets: tuple[str, ...], spawn: bool, no_record: bool) -> None:
    """Run SCENARIO_FILE, print its metrics, write DIR/<name>.rrd and DIR/<name>.json."""
    from hapticbed import output

    s, loop = prepare(scenario_file, sets)
    try:  # only now that the input is valid; a bad --out fails before the run, not after it
        Path(out_dir).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        fail(f"--out {out_dir}: cannot create the folder: {exc.strerror or exc}")
    res = loop.run(_progress(s.name))
    recording = s.record.enabled and not no_record
    try:
        paths = output.save(res, out_dir, recording=recording)
    except OSError as exc:
        fail(f"--out {out_dir}: cannot write the results: {exc.strerror or exc}")
    ticks = len(res.t)
    click.echo(f"{s.name}: {ticks} servo ticks at {s.servo.rate_hz:g} Hz "
               f"({ticks / max(res.wall_time_s, 1e-9):,.0f} ticks/s)")
    if res.diverged_at_s is not None:
        click.echo(f"  DIVERGED at t = {res.diverged_at_s:.4f} s")
    click.echo(metrics_table(res.metrics))
    for p in paths.values():
        click.echo(f"wrote {p}")
    if spawn and "rrd" in paths:
        import shutil
        import subprocess

        # the viewer ships with rerun-sdk as a script next to this Python (an un-activated venv)
        beside = Path(sys.executable).parent / "rerun"
        viewer = shutil.which("rerun") or (str(beside) if beside.exists() else None)
        if viewer is None:
            click.echo("--spawn: the 'rerun' viewer is not on PATH", err=True)
        else:
            subprocess.Popen([viewer, str(paths["rrd"])])


@main.command()
@click.argument("scenario_files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE",
              help="Override a field in every file, as for run (repeatable).")
def validate(scenario_files: tuple[str, ...], sets: tuple[str, ...]) -> None:
    """Check scenario files (schema, and that their blocks build on their device)."""
    for f in scenario_files:
        s, _ = prepare(f, sets)
        click.echo(f"ok  {f}  ({s.name}: {s.device.model}, {s.environment.type}, "
                   f"{s.duration_s:g} s at {s.servo.rate_hz:g} Hz)")


@main.command(name="list")
@click.argument("folder", default="scenarios", type=click.Path(file_okay=False))
def list_(folder: str) -> None:
    """List the scenarios in FOLDER and the registered blocks."""
    files = sorted(Path(folder).rglob("*.toml")) if Path(folder).is_dir() else []
    if files:
        click.echo(f"scenarios in {folder}:")
    for f in files:
        try:
            s = scn.load(f)
            click.echo(f"  {str(f):<48} {s.description.splitlines()[0] if s.description else s.name}")
        except scn.ScenarioError as exc:
            click.echo(f"  {str(f):<48} INVALID: {exc}")
    click.echo("registered blocks:")
    for section, reg in BLOCKS.items():
        click.echo(f"  {section:<12} {', '.join(reg.names())}")


@main.command()
@click.option("--duration", "duration_s", default=3.0, show_default=True, help="Simulated seconds.")
@click.option("--repeat", default=3, show_default=True, help="Repetitions (the median is reported).")
def bench(duration_s: float, repeat: int) -> None:
    """Servo-loop throughput against bare mujoco.mj_step on the same model, same substeps."""
    from hapticbed import bench as b

    click.echo(b.report(b.run(duration_s, repeat)))


from hapticbed.analysis.compare import compare_command  # noqa: E402  (issue 3: side-by-side runs)
from hapticbed.analysis.fme import fme_command  # noqa: E402  (issue 3: Kwon & Song FME)

main.add_command(fme_command)
main.add_command(compare_command)
from hapticbed.cli_check import check  # noqa: E402

main.add_command(check)
from hapticbed.cli_logs import inspect, rerun  # noqa: E402

main.add_command(inspect)
main.add_command(rerun)
from hapticbed.cli_interact import interact  # noqa: E402

main.add_command(interact)
from hapticbed.analysis.freqresp import command as _freqresp  # noqa: E402

main.add_command(_freqresp)
from hapticbed import sweep_cli  # noqa: E402  (issue 5: sweeps and Z-width maps)

main.add_command(sweep_cli.sweep)
main.add_command(sweep_cli.zwidth)

if __name__ == "__main__":
    main()
