"""Project CLI: ``kedro run`` is incremental by default.

Kedro has no setting for a default runner, so this module overrides the ``run`` command (Kedro
loads a project's ``cli.py`` after its own commands, and the project's win). It keeps every
option of Kedro's ``run`` and adds one:

- ``kedro run``: the :class:`~night_pipeline.runners.IncrementalRunner` skips every node whose
  outputs are up to date and runs independent nodes side by side, one per CPU core
  (``--runner-params workers=1``: one after another);
- ``kedro run --full``: runs every node (and records fresh fingerprints for the next run);
- ``kedro run --runner <Runner>``: that runner, as in plain Kedro (e.g. ``SequentialRunner``
  for a run that neither reads nor writes the manifest, or
  ``night_pipeline.runners.DaskRunner``).

A run refused because another run holds the data folder (``night_pipeline.run_lock``) ends with
``Error: another run is using the data folder …`` naming the holder, exit status 1.
"""

from __future__ import annotations

import click
from kedro.framework.cli.project import run as kedro_run

INCREMENTAL = "night_pipeline.runners.IncrementalRunner"

FULL_HELP = (
    "Run every node, even those whose outputs are up to date, and record fresh fingerprints "
    "(without it, `kedro run` skips up-to-date nodes; see docs/platform.md)."
)


@click.group(name="night_pipeline")
def cli() -> None:
    """Project commands."""


def _run(full: bool, **kwargs):
    """Kedro's ``run``, with the incremental runner unless another one is named."""
    if kwargs.get("runner") is None:
        kwargs["runner"] = INCREMENTAL
        # independent nodes side by side, one per core, unless told otherwise (workers=1)
        kwargs["runner_params"] = {"workers": "auto", **(kwargs.get("runner_params") or {})}
        if full:
            kwargs["runner_params"]["force"] = True
    elif full:
        raise click.UsageError("--full applies to the default (incremental) runner only; drop --runner.")
    from night_pipeline.run_lock import RunLocked

    try:
        return kedro_run.callback(**kwargs)
    except RunLocked as exc:  # another run holds the data folder: its holder in one line, no traceback
        raise click.ClickException(str(exc)) from None


run = click.Command(
    name="run",
    callback=_run,
    params=[*kedro_run.params, click.Option(["--full"], is_flag=True, default=False, help=FULL_HELP)],
    help=(
        "Run the pipeline, skipping nodes whose outputs are up to date (incremental); "
        "--full runs every node."
    ),
)
cli.add_command(run)
