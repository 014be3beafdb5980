"""Failure probabilities with exact (Clopper-Pearson) binomial confidence intervals."""

from __future__ import annotations

from dataclasses import dataclass

LEVEL = 0.95


@dataclass(frozen=True)
class Estimate:
    failures: int
    n: int
    low: float  # lower end of the confidence interval
    high: float  # upper end
    level: float = LEVEL

    @property
    def p(self) -> float:
        return self.failures / self.n if self.n else float("nan")

    def text(self) -> str:
        if not self.n:
            return "no samples"
        return (
            f"{self.p:.3g} ({self.failures}/{self.n}; {100 * self.level:g} % Clopper-Pearson interval "
            f"[{self.low:.3g}, {self.high:.3g}])"
        )


def clopper_pearson(failures: int, n: int, level: float = LEVEL) -> Estimate:
    """The exact interval: the p whose binomial tails at `failures` are (1 − level)/2 each."""
    if n <= 0:
        return Estimate(0, 0, 0.0, 1.0, level)
    from scipy.stats import binomtest

    ci = binomtest(failures, n).proportion_ci(confidence_level=level, method="exact")
    return Estimate(failures, n, float(ci.low), float(ci.high), level)


