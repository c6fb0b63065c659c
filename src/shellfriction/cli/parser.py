"""Pieces of the command line (used by :mod:`shellfriction.cli.commands`): an ArgumentParser whose
errors are one line with "did you mean ...?" (:class:`Parser`), the suggestion for a misspelt
name (:func:`did_you_mean`), and the table of every case key with its unit, default and valid
range that ``--help`` shows (:func:`keys_help`, built from :mod:`shellfriction.config`).
"""

from __future__ import annotations

import argparse
import dataclasses
import difflib
import inspect
import re

__all__ = ["Parser", "did_you_mean", "keys_help", "positive_int"]


# ======================================================================== argparse, one line
def did_you_mean(word, candidates) -> str:
    """"; did you mean X?" (or "X or Y") for a misspelt ``word``, else ""."""
    if not isinstance(word, str) or not word:
        return ""
    candidates = [str(c) for c in candidates]
    if word in candidates:
        return ""
    same_case = [c for c in candidates if c.casefold() == word.casefold()]
    matches = same_case[:1] or difflib.get_close_matches(word, candidates, n=2, cutoff=0.6)
    if not matches:
        return ""
    return "; did you mean " + " or ".join(matches) + "?"


def _all_options(parser) -> list:
    """The long options of ``parser`` and of its subcommands."""
    out = []
    for a in parser._actions:
        out += [o for o in a.option_strings if o.startswith("--")]
        for sub in (getattr(a, "choices", None) or {}).values() \
                if isinstance(a, argparse._SubParsersAction) else ():
            out += _all_options(sub)
    return sorted(set(out))


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, ``shellfriction: error: ...``, exit 2 (a
    misspelt choice or option gets "did you mean ...?"). ``epilog`` may be a callable that
    returns it: it is then called when the help is formatted (the case keys' table of
    :func:`keys_help` costs a command that prints no help 25 ms)."""

    def __init__(self, *args, epilog=None, **kwargs):
        self._epilog_of = epilog if callable(epilog) else None
        super().__init__(*args, epilog=None if callable(epilog) else epilog, **kwargs)

    def format_help(self):
        if self._epilog_of is not None:
            self.epilog, self._epilog_of = self._epilog_of(), None
        return super().format_help()

    def error(self, message):
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            message += did_you_mean(m.group(1), re.findall(r"'([^']*)'", m.group(2)))
        m = re.match(r"unrecognized arguments: (\S+)", message)
        if m and m.group(1).startswith("--"):
            message += did_you_mean(m.group(1).split("=")[0], _all_options(self))
        if "the following arguments are required: command" in message:
            message += (" (one of: solve, compare, sweep, plot, paper, limit, infer-friction; "
                        "see shellfriction --help)")
        message = " ".join(str(message).split())
        self.exit(2, f"shellfriction: error: {message}\n")


def positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"invalid value {text!r}: expected an integer >= 1 "
                                         "(the number of worker processes)")
    return n


# ============================================================================== --help text
def _field_comments() -> dict:
    """key -> description, from the comments of the Case fields (``# unit, description``)."""
    from ..config import case as config

    out = {}
    try:
        src = inspect.getsource(config.Case)
    except (OSError, TypeError):             # pragma: no cover - no source (frozen)
        return out
    for line in src.splitlines():
        m = re.match(r"\s+(\w+): [^=#]+ = .*?#\s*(.*)$", line)
        if m:
            text = m.group(2)
            start = text.index(")") + 1 if text.startswith("(") and ")" in text else 0
            head, sep, tail = text[start:].partition(", ")
            out[m.group(1)] = (tail if sep else text).strip()
    return out


def _range_text(key: str) -> str:
    from ..config import case as config

    if key in config.FLOAT_RANGES:
        lo, hi, lo_open, hi_open, _ = config.FLOAT_RANGES[key]
        text = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        if key == "b":
            text += ", and sqrt(a*L) < b < a^2/L"
        if key == "h":
            text += ", and max h*H <= condition_1_tol"
        return text
    if key in config.INT_RANGES:
        lo, hi = config.INT_RANGES[key]
        return f"integers in [{lo}, {hi}]"
    optional = config.OPTIONAL_FLOATS
    if key in optional:
        (lo, hi, lo_open, hi_open, _), fallback = optional[key]
        return (f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
                f" (default: {fallback})")
    from ..config.validate import CHOICES

    if key in CHOICES:
        return " | ".join(CHOICES[key])
    if key == "linear_solver":
        try:
            from ..solvers.linear.factorize import available_backends

            return " | ".join(["auto", *available_backends()])
        except ImportError:                   # pragma: no cover
            return "auto | a backend name"
    if key in ("profile_y", "profile_z"):
        return "a formula in x"
    if key.startswith("surface_"):
        return "a formula in x1, x2"
    if key == "profile_points":
        return ">= 8 [x2, y, z] triples (JSON)"
    if key == "contours_file":
        return "a CSV file of x1, y, z rows"
    if key == "layers":
        return "[thickness, E, nu] triples (JSON), thicknesses summing to L"
    if key == "wrap":
        return "open | closed"
    return "text" if key in getattr(config, "STR_KEYS", ()) else ""


def keys_help(width: int | None = None) -> str:
    """The table of every case key with its unit, default, valid range and meaning (for
    ``--help``), wrapped to ``width`` columns (default: the terminal's, as argparse wraps the
    options): a row whose columns do not fit continues on indented lines."""
    import shutil
    import textwrap

    from ..config import case as config
    from ..config.sources import PRESETS

    width = width or max(60, shutil.get_terminal_size((100, 24)).columns - 2)
    notes = _field_comments()
    rows = [("key", "unit", "default", "valid range", "meaning")]
    for f in dataclasses.fields(config.Case):
        unit = config.UNITS.get(f.name) or ("count" if f.name in config.INT_KEYS else "-")
        if f.name in ("profile_y", "profile_z"):
            unit = "m"
        elif f.name == "profile_points":
            unit = "rad, m, m"
        default = f.default if f.default is not dataclasses.MISSING else ""
        default = "''" if default == "" else "()" if default == () else f"{default:g}" \
            if isinstance(default, float) else str(default)
        rows.append((f.name, unit, default, _range_text(f.name), notes.get(f.name, "")))
    widths = [max(len(r[i]) for r in rows) for i in range(3)]
    lead = 2 + sum(w + 2 for w in widths)              # key, unit, default in columns
    lines = textwrap.wrap("case keys (--set KEY=VALUE, or in a TOML case file; SI units), "
                          "with their unit, default, valid range (or choices) and meaning:",
                          width)
    for r in rows:
        head = "  " + "".join(c.ljust(w + 2) for c, w in zip(r[:3], widths))
        rest = "; ".join(t for t in (r[3], r[4]) if t) if r[0] != "key" else \
            f"{r[3]}; {r[4]}"
        if width - lead >= 30:                           # range and meaning beside
            body = textwrap.wrap(rest, width - lead, break_on_hyphens=False) or [""]
            lines.append(head + body[0])
            lines += [" " * lead + t for t in body[1:]]
        else:                                            # a narrow terminal: below
            lines.append(head.rstrip())
            lines += textwrap.wrap(rest, width, initial_indent=" " * 6,
                                   subsequent_indent=" " * 6, break_on_hyphens=False)
    deltas = ", ".join(f"{k} = {t}/{ref}" for k, (ref, t) in sorted(config.DELTAS.items()))
    lines += [""] + textwrap.wrap(f"ratio keys (for --set and sweep --param): {deltas}.", width)
    lines += textwrap.wrap("presets (--preset): " + ", ".join(PRESETS) + ".", width)
    return "\n".join(lines)
