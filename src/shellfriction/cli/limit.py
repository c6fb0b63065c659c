"""``shellfriction limit``: the capstan test run forwards, the largest τ_max/τ₀ at which a case
has a static equilibrium held by friction (Model B, :mod:`shellfriction.models.limit`), beside
the closed forms; for Model A what it implies instead (a different quantity, said so)."""

from __future__ import annotations

from .options import HELP_FORMAT, case_args, case_of, common_args, emit_json, memory_arg

#: --law: one law, or both
LAW_CHOICES = ("coulomb", "kikuchi-oden", "both")


def positive_fraction(text: str) -> float:
    """A search tolerance in (0, 0.5)."""
    from ..errors import ParameterError

    try:
        v = float(text)
    except ValueError:
        raise ParameterError("--tolerance", text, "(0, 0.5)", "expected a number") from None
    if not 0.0 < v < 0.5:
        raise ParameterError("--tolerance", text, "(0, 0.5)")
    return v


def search_args(p) -> None:
    """--tolerance and the memory check (shared with ``infer-friction``)."""
    from ..config.validate import LIMIT_RTOL as RTOL

    p.add_argument("--tolerance", dest="rtol", type=positive_fraction, default=RTOL,
                   help=f"the search's bracket width, relative, in the exponent ln(ratio) "
                   f"(limit) or in nu_F (inverse) (default {RTOL:g})")
    memory_arg(p)


def add_limit(sub, epilog) -> None:
    """The ``limit`` subcommand's arguments."""
    p = sub.add_parser("limit", help="the largest tau_max/tau_0 with a static equilibrium "
                       "held by friction (a capstan test run forwards)",
                       description="Search the largest load ratio tau_max/tau_0 (tau_max = "
                       "ratio * tau_0) at which Model B has a static equilibrium held by "
                       "friction, by bisection on its existence classification; print it with "
                       "its bracket, the number of solves and the closed forms (capstan "
                       "exp(nu_F theta), thick body, rod, general surface in 3D). With --model "
                       "shell: what Model A implies instead (a different quantity).",
                       epilog=epilog, formatter_class=HELP_FORMAT)
    case_args(p)
    p.add_argument("--model", default="two-body", choices=["two-body", "shell"])
    p.add_argument("--law", default=None, choices=LAW_CHOICES,
                   help="Model B's friction law (default: the case's friction_law)")
    search_args(p)
    p.add_argument("--json", action="store_true", help="print the JSON summary on stdout")
    common_args(p)


def check_case_memory(case, ns, model: str = "two-body") -> None:
    """The memory check of one solve of the case (unless --no-memory-check)."""
    if not ns.no_memory_check:
        from ..models.memory import check_memory

        check_memory(case, model)


def bounds_text(b: dict) -> str:
    """The closed forms on one line."""
    parts = [f"capstan exp(nu_F theta) = {b['capstan']:.6g} (theta = {b['theta']:.5g} rad)",
             f"thick-body = {b['thick-body']:.6g}", f"rod = {b['rod']:.6g}"]
    if "general-surface" in b:
        parts.append(f"general-surface = {b['general-surface']:.6g} (geodesic strip, "
                     f"int kappa_n ds = {b['geodesic']:.5g}"
                     + (", truncated" if b["truncated"] else "") + ")")
    return "  closed forms: " + "; ".join(parts)


def num(v) -> str:
    """A number to 6 digits, or "none"."""
    return "none" if v is None else f"{v:.6g}"


def limit_text(s: dict) -> str:
    """The printed summary of one limit."""
    br = f"[{num(s['bracket'][0])}, {num(s['bracket'][1])}]"
    if s["model"] == "shell":
        head = ("Model A (shell) has a solution for every load ratio (Theorem 1): it has no "
                "friction limit. What it implies instead, a different quantity: the smallest "
                "tau_max/tau_0 at which its whole contact is at limiting equilibrium = "
                + num(s["ratio"])
                + f" (bracket {br}, {s['n_solves']} solves); its limiting fraction at the "
                f"capstan bound: {s['limiting_fraction_at_capstan']:.3f}")
    else:
        frac = "none" if s["ratio"] is None else f"{s['ratio'] / s['bounds']['capstan']:.4f}"
        head = (f"friction limit (Model B, {s['law']}): tau_max/tau_0 = {num(s['ratio'])}, the "
                f"largest ratio found held (bracket {br}, {s['n_solves']} solves, tolerance "
                f"{s['rtol']:g} in ln ln ratio); limit / capstan = {frac}")
    lines = [head, bounds_text(s["bounds"])]
    if s.get("note"):
        lines.append(f"  note: {s['note']}")
    return "\n".join(lines)


def run_limit(ns):
    """Search the limit; print it (or its JSON)."""
    from ..models.limit import friction_limit, shell_limit

    case = case_of(ns)
    check_case_memory(case, ns, "shell" if ns.model == "shell" else "two-body")
    if ns.model == "shell":
        s = shell_limit(case, rtol=ns.rtol).summary()
    else:
        laws = ["coulomb", "kikuchi-oden"] if ns.law == "both" else [ns.law or case.friction_law]
        runs = [friction_limit(case, law, rtol=ns.rtol).summary() for law in laws]
        s = dict(runs[0])
        s["laws"] = {r["law"]: dict(ratio=r["ratio"], bracket=r["bracket"],
                                    n_solves=r["n_solves"]) for r in runs}
    if ns.json:
        emit_json(s)
        return
    print(limit_text(s))
    for law, r in list(s.get("laws", {}).items())[1:]:
        print(f"friction limit (Model B, {law}): tau_max/tau_0 = {num(r['ratio'])} (bracket "
              f"[{num(r['bracket'][0])}, {num(r['bracket'][1])}], {r['n_solves']} solves)")
