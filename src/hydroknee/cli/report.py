"""``hydroknee report``: the interactive page of a result directory, after the fact."""

from __future__ import annotations

import click

from .common import Command, InputError, force_option, output_error


@click.command(cls=Command)
@click.argument("directory", metavar="DIR", type=click.Path(file_okay=False))
@force_option
def report(directory, force):
    """Write DIR/report.html, the interactive page of a result directory written by
    simulate, reproduce, ladder, compare, bode or sweep report (docs/html-report.md).

    The page is built from the directory's files only and opens offline. An existing
    report.html is replaced only with --force.
    """
    from ..outputs import OutputExistsError, OutputPathError
    from ..report_html import NotAResultDirectory, write_page

    try:
        path = write_page(directory, force=force)
    except OutputExistsError:
        raise InputError(f"{directory}/report.html exists; pass --force to replace "
                         "it") from None
    except OutputPathError as exc:
        raise output_error(exc) from None
    except NotAResultDirectory as exc:
        raise InputError(str(exc)) from None
    click.echo(f"wrote {path}")
