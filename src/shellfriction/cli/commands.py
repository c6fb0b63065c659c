"""The command line: ``shellfriction solve | compare | sweep | plot | paper | limit |
infer-friction``.

Exit status, one meaning each:

* 0: success;
* 2: a user error: a bad parameter value or key, a bad option (argparse's errors included), an
  unreadable or unsuitable input file, an existing file where a directory is wanted, a sweep
  directory in use by another sweep or holding another sweep, a case too large for the memory
  of this machine (unless ``--no-memory-check``), an output that cannot be written (a full
  disk, a blocked name: nothing is left half-written; stdout on a full device), a result file
  that declares more than the memory or holds a malformed attribute, a case file over 4 MiB, a
  Dask scheduler address that is malformed, unreachable or silent (probed for 10 s);
* 3: a failure: a solver failed (or reported a status other than "converged"), a sweep in
  which any case failed (the finished cases are kept; the message says where the errors are)
  or whose process pool broke;
* 130 / 128 + signum: interrupted by Ctrl-C (also while starting) / SIGTERM / SIGHUP;
* 141 (128 + SIGPIPE), quietly: stdout was closed early (``| head``);
* 1: anything unexpected (a bug: rerun with ``--verbose`` for the traceback).

Every error is one line on stderr, ``shellfriction: error: ...`` (``solver failed`` for a
solver), naming the parameter, its value and its valid range, with "did you mean ...?" for a
misspelt name; no usage block, no traceback unless ``--verbose``. Results go to stdout: the
summary of ``solve`` / ``compare`` / ``sweep`` (or exactly one JSON object with ``--json``);
progress and "wrote ..." lines go to stderr (silenced by ``-q``).

``--plot`` needs ``--out DIR`` (the figures are written there); without it the command is
refused.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import sys
import textwrap
import warnings

from .. import errors
from ..errors import ParameterError, ShellFrictionError, SolverError
from . import infer, limit, paper, plot, solve, sweep
from .options import HELP_FORMAT
from .parser import Parser, did_you_mean, keys_help
from .sweep import CasesFailed

log = logging.getLogger("shellfriction")

DESCRIPTION = (
    "Frictional contact of a thin body with a curved elastic foundation. Solve one case with "
    "Model A (a Koiter shell whose friction condition makes the problem an exact convex "
    "minimisation) or Model B (two elastic bodies with regularised Coulomb friction), compare "
    "the two models, sweep one parameter over a list of values, plot result files, or "
    "regenerate the paper's figures and report.")


# ================================================================================ the parser
#: command -> (the function adding its subparser, the function running it)
COMMANDS = {"solve": (solve.add_solve, solve.run_solve),
            "compare": (solve.add_compare, solve.run_compare),
            "sweep": (sweep.add_sweep, sweep.run_sweep),
            "plot": (plot.add_plot, plot.run_plot),
            "paper": (paper.add_paper, paper.run_paper),
            "limit": (limit.add_limit, limit.run_limit),
            "infer-friction": (infer.add_infer, infer.run_infer)}


def build_parser() -> Parser:
    """The parser of every command (each adds its own subparser)."""
    from .. import __version__

    epilog = keys_help                   # formatted when a help is printed
    import shutil

    width = min(92, max(60, shutil.get_terminal_size((100, 24)).columns - 2))
    ap = Parser(prog="shellfriction", description=textwrap.fill(DESCRIPTION, width),
                epilog=epilog, formatter_class=HELP_FORMAT)
    ap.add_argument("--version", action="version", version=f"shellfriction {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="command",
                            parser_class=Parser)
    for add, _ in COMMANDS.values():
        add(sub, epilog)
    return ap


class _StderrHandler(logging.StreamHandler):
    """A handler writing to the *current* ``sys.stderr`` (not the one at the first call of
    :func:`main`), so that repeated in-process calls with a redirected stderr (pytest's capsys,
    notebooks) do not write to a stale, possibly closed, stream."""

    def __init__(self):
        logging.Handler.__init__(self)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):             # StreamHandler.setStream assigns it; ignore
        pass


def main(argv=None) -> int:
    """Run the command line (see the module docstring for the exit statuses).

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status.
    """
    try:
        return _main(argv)
    except KeyboardInterrupt:            # while the parser or the libraries load
        print("shellfriction: interrupted", file=sys.stderr)
        return 130


def _main(argv) -> int:
    ap = build_parser()
    ns = ap.parse_args(argv)
    if getattr(ns, "plot", False) and getattr(ns, "out", None) is None:
        ap.error("argument --plot: needs --out DIR (the directory the figures are written to)")
    level = logging.ERROR if ns.quiet else (logging.DEBUG if ns.verbose else logging.INFO)
    if not log.handlers:                 # configure our logger only (not the root: libraries
        h = _StderrHandler()             # such as fontTools log at INFO)
        h.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(h)
        log.propagate = False
    log.setLevel(level)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")        # inherited by sweep workers
    from ..infra.signals import Interrupted

    out = io.StringIO()                  # stdout is written once, at the end: a failed write
    code = None                          # (a full disk, a closed pipe) is then one line
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(out):
            _one_line_warnings(quiet=ns.quiet)
            code = int(COMMANDS[ns.command][1](ns) or 0)
    except KeyboardInterrupt:
        message, code, details = "interrupted (finished sweep cases are kept)", 130, ()
    except Interrupted as exc:
        message, code, details = f"{exc} (finished sweep cases are kept)", 128 + exc.signum, ()
    except Exception as exc:             # one line and no traceback unless --verbose
        if ns.verbose:
            _write_stdout(out.getvalue(), report=False)
            raise
        message, code = _error_line(exc)
        details = getattr(exc, "details", ())          # e.g. one line per bad row of a file
    else:
        message, details = None, ()
    failed = _write_stdout(out.getvalue(), report=message is None)
    if message is not None:              # the command's own error first (one line)
        print(f"shellfriction: {message}", file=sys.stderr)
        for line in details:
            print(f"shellfriction:   {line}", file=sys.stderr)
        return code
    return code if failed is None else failed


def _error_line(exc: Exception) -> tuple[str, int]:
    """(the error's one line after "shellfriction: ", the exit status)."""
    prefix, code = _classify(exc)
    first = (str(exc).splitlines() or [""])[0]
    if isinstance(exc, ParameterError):
        first += _suggestion(exc)
    if code == 1:                        # unexpected, e.g. a singular factorisation
        first = f"{type(exc).__name__}: {first} (rerun with --verbose for the traceback)"
    return f"{prefix}: {first}", code


#: the exit status when stdout was closed early (``| head``): 128 + SIGPIPE, quietly
EXIT_PIPE = 141


def _write_stdout(text: str, report: bool = True) -> int | None:
    """Write the command's output to stdout; None if it went, else the exit status: 141 for a
    closed pipe (quietly), 2 for any other failed write (one line, unless not ``report``: a
    full disk, /dev/full). The interpreter's last flush then writes to /dev/null, so nothing
    more is said."""
    try:
        if text:
            sys.stdout.write(text)
        sys.stdout.flush()
        return None
    except BrokenPipeError:
        _stdout_to_devnull()
        return EXIT_PIPE
    except OSError as exc:
        _stdout_to_devnull()
        why = exc.strerror or type(exc).__name__
        if report:
            print(f"shellfriction: error: cannot write the output to stdout: {why}",
                  file=sys.stderr)
        return 2


def _stdout_to_devnull() -> None:
    """Point stdout's file descriptor at /dev/null (where it has one)."""
    try:
        fd = sys.stdout.fileno()
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, fd)
        os.close(null)
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        pass


def _one_line_warnings(quiet: bool) -> None:
    """Inside ``warnings.catch_warnings()``: the package's warnings (a model out of its range,
    an element that may lock) as one line each on stderr, ``shellfriction: warning: ...``
    (none with ``-q``: they are in the result files too); numerical RuntimeWarnings of numpy
    and scipy (an overflow in a bound that is then reported as such) stay off the terminal."""
    warnings.simplefilter("ignore", RuntimeWarning)
    if quiet:
        warnings.simplefilter("ignore", UserWarning)
        return

    def show(message, category, filename, lineno, file=None, line=None):
        first = (str(message).splitlines() or [""])[0]
        print(f"shellfriction: warning: {first}", file=sys.stderr)
    warnings.showwarning = show


def _suggestion(exc: ParameterError) -> str:
    """" ; did you mean nu_F?" for a misspelt key, parameter or choice."""
    from ..config.case import DELTA_KEYS, KEYS

    keys = (*KEYS, *sorted(DELTA_KEYS))
    valid = str(getattr(exc, "valid", ""))
    if exc.name in ("param", "--param"):
        return did_you_mean(exc.value, keys)
    if exc.name in keys or not valid.startswith("one of: "):
        return ""
    candidates = [c.strip() for c in valid[len("one of: "):].split(",")]
    word = exc.value if exc.name.startswith("-") or exc.name in ("model", "task", "profile") \
        else exc.name
    return did_you_mean(word, candidates)


def _classify(exc) -> tuple[str, int]:
    """(message prefix, exit status): user errors 2, solver and sweep failures 3, anything
    else 1."""
    resource_error = getattr(errors, "ResourceError", None)
    if resource_error is not None and isinstance(exc, resource_error):
        return "error", 2
    if isinstance(exc, CasesFailed):
        return "error", exc.code
    if isinstance(exc, SolverError):
        return "solver failed", 3
    from ..studies.sweep import SweepError

    if isinstance(exc, SweepError):
        return "sweep failed", 3
    if isinstance(exc, (ShellFrictionError, ImportError)):   # incl. ParameterError
        return "error", 2
    return "failed", 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
