"""The validator's answers: one :class:`Violation` per failed check, a :class:`ValidationReport`."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ValidationReport", "Violation"]


@dataclass(frozen=True)
class Violation:
    """One failed check.

    Attributes
    ----------
    check : str
        The check that failed: ``scene``, ``samples``, ``finite``, ``times``, ``limits``,
        ``bounds``, ``collision``, ``occlusion``, ``distance``, ``direction``,
        ``view_angle``, ``consistency``, ``speed`` or ``waypoints``.
    message : str
        One sentence for people.
    sample : int or None
        The sample at fault, for a check made at a sample (None otherwise).
    t : float or None
        The time in seconds: of the sample, or of the instant found inside an interval.
    interval : int or None
        For a check of the motion between samples: ``k`` of the interval
        ``[t_k, t_(k+1)]`` (None otherwise).
    tau : float or None
        The instant found, as a fraction of the interval: ``t = t_k + tau * (t_(k+1) - t_k)``.
    obstacle : str or None
        The id of the obstacle involved, when there is one.
    unproved : bool
        True when no violating instant was found but the interval could not be proved
        clear within the method's depth (the cone check); ``t`` and ``tau`` then name the
        middle of a sub-interval that stayed unproved. Such a plan is not valid: an ``ok``
        plan must be proved.
    """

    check: str
    message: str
    sample: int | None = None
    t: float | None = None
    interval: int | None = None
    tau: float | None = None
    obstacle: str | None = None
    unproved: bool = False

    def __str__(self) -> str:
        if self.interval is not None:
            where = f"interval {self.interval}"
            if self.t is not None:
                where += f" at t = {self.t:.6g} s (tau {self.tau:.4f})" if self.tau is not None else f" at t = {self.t:.6g} s"
            where += ": "
        elif self.sample is not None:
            where = f"sample {self.sample} (t = {self.t:.3f} s): " if self.t is not None else f"sample {self.sample}: "
        else:
            where = ""
        return f"{where}{self.check}: {self.message}"


@dataclass(frozen=True)
class ValidationReport:
    """The validator's verdict: ``ok`` iff there are no violations.

    Attributes
    ----------
    violations : tuple of Violation
        Whole-plan checks first, then by sample or interval.
    checked_samples : int
    checks : tuple of str
        The checks made.
    checked_intervals : int
        Intervals between samples whose motion was checked (0 with ``continuous=False``).
    continuous : bool
        Whether the motion between samples was checked (linear interpolation), or only
        the samples.
    limits_from : {"caller", "plan"}
        Where the limits came from: the caller's ``params`` (an independent check) or the
        plan's own ``params`` (the plan is checked against what it says of itself).
    waypoints_from : {"caller", "plan"}
        Where the waypoints of the waypoint check came from.
    """

    violations: tuple[Violation, ...]
    checked_samples: int
    checks: tuple[str, ...]
    checked_intervals: int = 0
    continuous: bool = False
    limits_from: str = "plan"
    waypoints_from: str = "plan"

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def intervals(self) -> tuple[int, ...]:
        """The intervals with at least one violation, in order."""
        return tuple(sorted({v.interval for v in self.violations if v.interval is not None}))

    def summary(self) -> str:
        """One line for a valid plan; the first 20 violations of an invalid one."""
        if self.continuous:
            scope = (f"{self.checked_samples} samples and {self.checked_intervals} intervals "
                     f"(every instant, linear interpolation)")
        else:
            scope = f"{self.checked_samples} samples (at the samples only, not between them)"
        source = ("limits from the caller" if self.limits_from == "caller"
                  else "limits from the plan's own params, not independent ones")
        source += "; waypoints from the caller" if self.waypoints_from == "caller" else "; waypoints from the plan"
        if self.ok:
            return f"valid: {scope} pass {len(self.checks)} checks ({', '.join(self.checks)}); {source}"
        lines = [f"INVALID: {len(self.violations)} violation(s) in {scope}; {source}"]
        lines += [f"  {v}" for v in self.violations[:20]]
        if len(self.violations) > 20:
            lines.append(f"  ... and {len(self.violations) - 20} more")
        return "\n".join(lines)
