"""Typer CLI: `python -m pipeline <stage> [--task T] [--policy P] [--condition C] [--method M]
[--params FILE]`. The commands are generated from the stage table (pipeline/dag.py); each
imports its stage module only when it runs, so `--help` stays instant."""

from __future__ import annotations

import importlib
import inspect
import sys
from pathlib import Path

import typer

from pipeline.dag import STAGES, StageSpec

app = typer.Typer(
    no_args_is_help=True,
    add_completion=False,
    help="FAIL-Detect pipeline stages (each one is a DVC stage in dvc.yaml).",
    pretty_exceptions_enable=False,
)

AXIS_HELP = {
    "task": "task name from params `tasks`",
    "policy": "policy name from params `policies`",
    "condition": "condition from params `conditions`",
    "method": "score method from params `methods`",
    "fusion": "fusion name from params `fusions`",
}


@app.callback()
def _root() -> None:
    """FAIL-Detect pipeline stages (each one is a DVC stage in dvc.yaml)."""


def _fail(msg: str, code: int = 2) -> None:
    typer.secho(f"error: {msg}", fg=typer.colors.RED, err=True)
    raise typer.Exit(code=code)


def _run(module: str, **kwargs) -> None:
    from pipeline.core.errors import Interrupted, PipelineError

    try:
        importlib.import_module(f"pipeline.stages.{module}").run(**kwargs)
    except PipelineError as exc:
        _fail(str(exc))
    except Interrupted as exc:
        _fail(str(exc), code=130)
    except KeyboardInterrupt:
        _fail("interrupted; no partial output was written", code=130)


def _command(spec: StageSpec):
    """A Typer command with one required option per fan-out axis, plus --params."""

    def command(**kwargs) -> None:
        _run(spec.module, **kwargs)

    params = [
        inspect.Parameter(
            axis,
            inspect.Parameter.KEYWORD_ONLY,
            annotation=str,
            default=typer.Option(..., f"--{axis}", help=AXIS_HELP[axis]),
        )
        for axis in spec.axes
    ]
    params.append(
        inspect.Parameter(
            "params",
            inspect.Parameter.KEYWORD_ONLY,
            annotation=Path,
            default=typer.Option(Path("params.yaml"), "--params", help="params file to read"),
        )
    )
    command.__signature__ = inspect.Signature(params)
    command.__doc__ = spec.help
    command.__name__ = spec.module
    return command


for _spec in STAGES:
    app.command(_spec.name)(_command(_spec))


@app.command("export-demos")
def export_demos(
    out: Path = typer.Argument(..., help="the HDF5 file to write"),
    task: str = typer.Option(..., "--task", help=AXIS_HELP["task"]),
    fmt: str = typer.Option("robomimic", "--format", help="the layout: robomimic"),
    params: Path = typer.Option(Path("params.yaml"), "--params", help="params file to read"),
) -> None:
    """Our demos data/demos/<task>.zarr in robomimic's HDF5 layout (a command, not a DVC stage)."""
    _run("export_demos", task=task, fmt=fmt, out=out, params=params)


@app.command("doctor")
def doctor(
    probes: bool = typer.Option(True, "--probes/--no-probes", help="run the kernel probes (~30 s)"),
) -> None:
    """Can this machine reproduce dvc.lock byte for byte? The CPU, the pinned levels, the versions,
    the kernel probes against their reference; exit 0 when every check passes, 1 otherwise."""
    from pipeline.core.doctor import run

    raise typer.Exit(code=run(probes, echo=typer.echo))


def main(argv: list[str] | None = None) -> None:
    app(args=argv if argv is not None else sys.argv[1:], prog_name="pipeline")


if __name__ == "__main__":  # pragma: no cover
    main()
