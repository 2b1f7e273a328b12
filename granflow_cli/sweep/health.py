"""Did a run go wrong?  Flag counts, the likely cause when most entries are invalid, --strict.

Read from the result itself (its CF flag variables, as :class:`~granflow_cli.io.reader.Flags`),
so ``granflow sweep``, the Python API and ``granflow info`` say the same thing about the
same file.
"""

import numpy as np

from granflow_cli.glossary import REGIME_FLAGS
from granflow_cli.io.errors import UserError
from granflow_cli.model.closures import no_solution_threshold
from granflow_cli.wording import plural

#: Meanings that carry a number: an entry with any other flag is not valid.
USABLE = ("valid", "valid_ill_conditioned")
#: Entries another shard computes: neither valid nor a failure of this run.
ELSEWHERE = ("not_computed",)
#: The velocity status each regime flag goes with: at a monotone entry, the status says
#: how (12) compares with the full model; a flow reversal is in both.
PARTNER = {"flow_regime": "velocity_status", "flow_regime_bvp": "velocity_status_bvp"}
#: The velocity status's meanings that only a monotone flow has (the comparison with (12)).
COMPARISON = ("valid", "valid_ill_conditioned", "root_not_converged", "no_root_at_ratio_full",
              "outer_not_monotone", "not_resolved")


def invalid_counts(counts):
    """``{flag variable: (n_invalid, n_total, {meaning: count})}`` where anything is invalid."""
    out = {}
    for name, by_meaning in counts.items():
        if name in REGIME_FLAGS:  # a reversing flow is a result, not a failure
            continue
        total = sum(n for m, n in by_meaning.items() if m not in ELSEWHERE)
        bad = {m: n for m, n in by_meaning.items() if n and m not in USABLE + ELSEWHERE}
        if bad:
            out[name] = (sum(bad.values()), total, bad)
    return out


def summary_lines(flags):
    """One line per flag variable with invalid entries: ``status: 12 of 30 not valid
    (no_root 10, no_compressible_solution 2)``."""
    lines = []
    for name, (bad, total, meanings) in invalid_counts(flags.counts).items():
        parts = ", ".join(f"{m} {n}" for m, n in sorted(meanings.items(), key=lambda i: -i[1]))
        lines.append(f"{name}: {bad} of {plural(total, 'value')} not valid ({parts})")
    return lines


def regime_lines(flags):
    """One line per flow-regime flag: how many solved entries flow monotonically."""
    lines = []
    for name in REGIME_FLAGS:
        counts = flags.counts.get(name)
        if counts is None:
            continue
        solved = {m: n for m, n in counts.items() if n and m not in ELSEWHERE}
        total = sum(solved.values())
        others = ", ".join(f"{m} {n}" for m, n in sorted(solved.items(), key=lambda i: -i[1])
                           if m != "monotone")
        lines.append(f"{name}: monotone at {solved.get('monotone', 0)} of "
                     f"{plural(total, 'solved entry', 'solved entries')}"
                     + (f" ({others})" if others else ""))
    return lines


def _regime_warning(flags, name):
    """The warning of a regime flag whose solved entries are mostly not monotone: how
    many are, and what (12) makes of them (their velocity status)."""
    counts = flags.counts[name]
    solved = {m: n for m, n in counts.items() if n and m not in ELSEWHERE}
    total = sum(solved.values())
    monotone = solved.get("monotone", 0)
    if not total or 2 * monotone > total:
        return None
    reversed_ = solved.get("flow_reversal", 0)
    zero = "full_first_zero" + name[len("flow_regime"):]
    text = (f"{name}: the full model's flow is monotone at {monotone} of {total} solved "
            f"entries" + (f" and reverses at {reversed_} (u' vanishes inside the layer, at "
                          f"{zero})" if reversed_ else "")
            + ("; granflow plot --figure regime maps where it is monotone"
               if name == "flow_regime_bvp" else ""))
    partner = flags.counts.get(PARTNER[name], {})
    compared = {m: partner.get(m, 0) for m in COMPARISON if partner.get(m, 0)}
    if monotone and compared:
        text += (f"; at the monotone ones {PARTNER[name]} says how (12) compares: "
                 + ", ".join(f"{m} {n}" for m, n in compared.items()))
    return text


def likely_causes(flags):
    """Warnings for flag variables whose entries are mostly invalid, with the likely cause;
    for the full model, what its flow-regime flags say (a flow reversal is the regime's
    business, not a failure of the velocity status)."""
    found = {}  # (share, meaning) -> flag variables: one warning for a cause they share
    regimes = [n for n in REGIME_FLAGS if n in flags.counts]
    partners = {PARTNER[n] for n in regimes}
    for name, (bad, total, meanings) in invalid_counts(flags.counts).items():
        if name in partners:  # its reversals are told by the regime flag
            bad -= meanings.pop("flow_reversal", 0)
            if not bad:
                continue
        if not total or 2 * bad <= total:
            continue
        meaning = max(meanings, key=meanings.get)
        share = "all" if bad == total else f"{100.0 * bad / total:.0f} %"
        mostly = "" if meanings[meaning] == bad else \
            f", mostly {meaning} ({meanings[meaning]} of {total})"
        found.setdefault((share, meaning, mostly), []).append(name)
    warnings = [w for w in (_regime_warning(flags, n) for n in regimes) if w]
    for (share, meaning, mostly), names in found.items():
        what = f"is {meaning}" if not mostly else f"is not valid{mostly}"
        cause = _cause(flags, meaning)
        warnings.append(f"{share} of {' and '.join(names)} {what}"
                        + (f": {cause}" if cause else ""))
    return warnings


def _cause(flags, meaning):
    if meaning == "no_compressible_solution" and flags.theta is not None:
        threshold = no_solution_threshold(*_fits(flags))
        theta = flags.theta
        if np.isfinite(threshold) and np.all(theta < threshold):
            hint = "; degrees expected" if np.nanmax(theta) < 2 * np.pi else ""
            return (f"all theta below {threshold:.2f} deg: no compressible solution "
                    f"(phi_bar >= phi_max by the fits (8)){hint}")
        return f"theta below {threshold:.2f} deg has no compressible solution"
    if meaning == "eta_undefined":
        return ("eta of (10b) needs tan(theta) > mu_s: check material.mu_s against "
                "tan of the inclinations")
    if meaning == "no_root":
        return ("the ratios lie beyond the small-C limit R0 (ratio_limit) where (13) has no "
                "real root: use more negative ratios")
    if meaning in ("bvp_below_threshold",):
        return "alpha* below the threshold alpha*_c: raise phi_bvp.alpha or use mode = \"regular\""
    if meaning == "flow_reversal":
        return ("at these entries u' of the full model vanishes inside the layer, at "
                "full_first_zero* (granflow plot --figure regime maps where its flow is "
                "monotone)")
    if meaning == "task_error":
        return "tasks raised: their errors are in the messages of task_error_kind (granflow info)"
    return ""


def _fits(flags):
    """The closure coefficients of a file: its numeric attributes; a file written before
    them has them only in its ``config`` text (its [closure] table, the defaults without
    one)."""
    import tomllib

    from granflow_cli.model.closures import PHI_BAR_FIT, PHI_MAX_FIT

    names = ("closure_phi_max_slope", "closure_phi_max_intercept", "closure_phi_bar_slope",
             "closure_phi_bar_intercept")
    if all(n in flags.numbers for n in names):
        return tuple(flags.numbers[n] for n in names)
    try:
        closure = tomllib.loads(flags.config).get("closure", {})
    except tomllib.TOMLDecodeError:
        closure = {}
    return (closure.get("phi_max_slope", PHI_MAX_FIT[0]),
            closure.get("phi_max_intercept", PHI_MAX_FIT[1]),
            closure.get("phi_bar_slope", PHI_BAR_FIT[0]),
            closure.get("phi_bar_intercept", PHI_BAR_FIT[1]))


def check_strict(ds, key="--strict"):
    """Raise a one-line :class:`UserError` if any entry of ``ds`` is not valid."""
    from granflow_cli.io.reader import Flags

    lines = summary_lines(Flags.of_dataset(ds))
    if lines:
        raise UserError(key, "on", "the run has invalid entries: " + "; ".join(lines))
