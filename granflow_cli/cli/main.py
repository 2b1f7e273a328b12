"""The ``granflow`` click group.  Commands are registered from their own modules.

User errors (:class:`granflow_cli.io.errors.UserError`, raised by the config parser and
the output checks) are mapped here, in one place, to a one-line ``Error: ...`` message and
exit status 2, without a traceback; ``granflow --traceback ...`` shows the stack instead.
"""

import os
import shlex
import sys

import click

from granflow_cli.version import __version__

#: Exit status of refused input (bad config, bad output path): nothing was computed.
EXIT_USER_ERROR = 2
# A sweep stopped by a signal exits with 128 + the signal (130 after Ctrl-C, 143 after
# SIGTERM), with the finished work kept: see granflow_cli/cli/sweep.py.


class UserFacingError(click.ClickException):
    """A one-line error that exits with status 2."""

    exit_code = EXIT_USER_ERROR


class GranflowGroup(click.Group):
    """Remembers the command line (for ``history``) and maps errors to exit codes."""

    def main(self, args=None, *posargs, **kwargs):
        self.argv = list(sys.argv[1:] if args is None else args)
        return super().main(args, *posargs, **kwargs)

    def invoke(self, ctx):
        from granflow_cli.io.errors import UserError

        show_traceback = bool(ctx.params.get("traceback")) or \
            os.environ.get("GRANFLOW_TRACEBACK") == "1"
        try:
            return super().invoke(ctx)
        except UserError as error:
            if show_traceback:
                raise
            raise UserFacingError(str(error)) from None
        except (click.exceptions.Exit, click.ClickException, click.Abort):
            raise
        except BrokenPipeError:
            # the reader went away (`granflow info x.nc | head`): not an error of ours; the
            # rest of stdout goes nowhere, as the Python docs advise
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            ctx.exit(141)  # 128 + SIGPIPE, as a shell reports a reader that closed
        except Exception as error:
            if show_traceback:
                raise
            text = " ".join(f"{type(error).__name__}: {error}".split())
            raise click.ClickException(f"internal error: {text} (rerun as 'granflow --traceback "
                                       "...' for the details, and report it)") from None

    def command_line(self):
        """``granflow <args>`` as typed, for the history attribute."""
        return shlex.join(["granflow"] + getattr(self, "argv", []))


@click.group(cls=GranflowGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="granflow")
@click.option("--traceback", is_flag=True, help="Show the Python traceback of an error.")
def main(traceback):
    """granflow: parameter sweeps of the compressible nonlocal incline-flow model.

    \b
    Quick start:
      granflow plan configs/default.toml     # what would be computed
      granflow sweep configs/default.toml    # compute it: outputs/default.nc
      granflow info outputs/default.nc       # what is in the file
    
    Batch job arrays: `granflow sweep CONFIG --shard K/N`, then `granflow merge`.
    """


def _register():
    from . import bench, info, merge, plan, sweep

    main.add_command(sweep.sweep)
    main.add_command(plan.plan)
    main.add_command(info.info)
    main.add_command(merge.merge)
    main.add_command(bench.bench)
    from . import plot, report

    main.add_command(plot.plot)
    main.add_command(report.report)


_register()

if __name__ == "__main__":  # pragma: no cover
    main()
