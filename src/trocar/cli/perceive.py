"""``trocar perceive`` and ``trocar bench vision``: how well the hand's stereo pair sees the table.

:func:`register` adds both commands to the app (``cli/app.py`` calls it once) and hands over the
app module, whose scenario loading, error handling and tables the commands share (this module
does not import it: the app imports this one).
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from trocar.cli.output import echo_json

#: The ``trocar.cli.app`` module, set by :func:`register`.
_cli: dict[str, ModuleType] = {}


def _app() -> ModuleType:
    return _cli["app"]


def perceive(
    scenario: Annotated[
        str,
        typer.Argument(help="Scenario TOML file, or the name of a shipped scenario (e.g. rp3b)."),
    ] = "rp3b",
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of tables.")
    ] = False,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Directory for left.png and right.png with the contours, grasp points and "
            "reprojected estimates drawn on them (created if missing)."
        ),
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Override the scenario's seed.")] = None,
) -> None:
    """Place the instruments as the scenario says, look from the scan pose and locate each one.

    The instruments go where `[[table.instruments]]` and the seeded `[table]` jitter put them
    and settle on the table; the arm stands at the table scan pose; the stereo pair is rendered
    under `[camera]` light_scale, width and height. Detection, identification (the handle's code
    band) and the stereo pose use the colour images and camera models only. Prints per instrument
    name, detected, position_m, quaternion_wxyz and axis (unit shaft direction toward the tip),
    and apart from them the simulator's pose and the errors (`truth`). Exit code 0 when every
    instrument is located, 1 otherwise, 2 on bad input.
    """
    cli = _app()
    err = Console(stderr=True)

    def work() -> dict[str, Any]:
        from trocar.perception.overlay import annotate, write_rgb
        from trocar.task.perceive import perceive_scenario, view_to_dict

        spec = cli._load(scenario, seed)
        view = perceive_scenario(spec)
        result = view_to_dict(view)
        result["scenario"] = spec.name
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            pair = view.pair
            for side, image, camera in (
                ("left", pair.left, pair.left_camera),
                ("right", pair.right, pair.right_camera),
            ):
                found = {n: getattr(e, side) for n, e in view.estimates.items()}
                write_rgb(str(out / f"{side}.png"), annotate(image, camera, found, view.estimates))
            result["images"] = [str(out / "left.png"), str(out / "right.png")]
        return result

    result = cli._guarded(err, work)
    located = all(row["reason"] == "" for row in result["instruments"])
    if as_json:
        echo_json(result)
    else:
        _print_perception(result)
    raise typer.Exit(cli.EXIT_OK if located else cli.EXIT_FAILED)


def _number(value: object, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}g}"


def _print_perception(result: dict[str, Any]) -> None:
    console = Console()
    table = Table(title=escape(f"trocar perceive {result['scenario']}"))
    for header in ("instrument", "detected", "position [m]", "axis", "error [mm]", "axis [deg]"):
        table.add_column(escape(header))
    for row in result["instruments"]:
        truth = result["truth"].get(row["name"], {})
        error = truth.get("position_error_m")
        axis_error = truth.get("axis_error_rad")
        table.add_row(
            escape(row["name"]),
            "yes" if row["detected"] else escape(f"no ({row['reason']})"),
            " ".join(_number(v, 4) for v in row["position_m"]),
            " ".join(_number(v, 3) for v in row["axis"]),
            _number(None if error is None else 1e3 * error, 3),
            _number(None if axis_error is None else float(axis_error) * 57.29577951308232, 3),
        )
    console.print(table)
    console.print(f"detection and stereo: {result['frame_ms']:.1f} ms per stereo pair")
    for path in result.get("images", []):
        console.print(f"image: {escape(path)}", soft_wrap=True)


def bench_vision(
    placements: Annotated[int, typer.Option(min=1, help="Seeded random placements.")] = 200,
    seed: Annotated[int, typer.Option(help="Seed of the placements.")] = 0,
    width: Annotated[int, typer.Option(min=64, help="Image width [px].")] = 1280,
    height: Annotated[int, typer.Option(min=48, help="Image height [px].")] = 720,
    picks: Annotated[
        int, typer.Option(min=1, help="Physics picks on vision of the dynamic part.")
    ] = 20,
    static_only: Annotated[
        bool, typer.Option("--static-only", help="Only the static part (no servoing, no picks).")
    ] = False,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of a table.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress on stderr.")] = False,
) -> None:
    """Perception accuracy and speed on seeded random placements of all four instruments.

    Each placement jitters every instrument by up to +-3 cm and +-25 deg and scales the light by
    0.6x to 1.4x; the instruments settle on the table, the stereo pair looks from the scan pose.
    Reports detection and identification rates, position, axis and roll errors against the
    simulator's poses, the time of detection and stereo per stereo pair, and the port estimate's
    errors against the fulcrum sites. Unless `--static-only`, the dynamic part follows: visual
    servoing and `--picks` physics picks on vision (minutes each).
    """
    from trocar.bench.vision import run_vision_benchmark
    from trocar.cli.progress import stage

    cli = _app()
    text = f"bench vision: {placements} placements"
    result = cli._guarded(
        Console(stderr=True),
        lambda: run_vision_benchmark(
            placements=placements,
            seed=seed,
            width=width,
            height=height,
            picks=picks,
            dynamic=not static_only,
        ),
        stage(cli._progress_console(quiet), text),
    )
    if as_json:
        echo_json(result)
        return
    cli._print_table(f"trocar bench vision ({placements} placements, seed {seed})", result)


def register(app: typer.Typer, bench_app: typer.Typer, cli: ModuleType) -> None:
    """Add ``perceive`` to ``app`` and ``vision`` to ``bench_app``; ``cli`` is the app module."""
    _cli["app"] = cli
    app.command("perceive")(perceive)
    bench_app.command("vision")(bench_vision)


__all__ = ["bench_vision", "perceive", "register"]
