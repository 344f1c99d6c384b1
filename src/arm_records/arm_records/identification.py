"""The identification's summary: the ``/identify/result`` message of an identification's
bag (beside the identified prediction's /optimizer/* topics) and ``identification.yaml`` of
``arm-identify weights``. arm_optimizer's identification (inverse optimal control, thesis
section 6.4.4) writes it; the report and the compare read it.

Weights are on the simplex (non-negative, summing to 1) over the named criteria, each
criterion normalised by its ``scales`` entry (its value at the base problem's optimum);
angles in degrees, durations in seconds.
"""
from __future__ import annotations

from dataclasses import dataclass

from .checked import YamlRecord, opt, req

IDENTIFICATION_FORMAT = "arm_optimizer.identification/1"


@dataclass
class IdentificationSummary(YamlRecord):
    """Identified weights of criteria and how well their prediction fits the trials."""
    WHAT = "identification summary"
    FORMAT = IDENTIFICATION_FORMAT

    problem: str = req("str")
    criteria: list = req("list[str]")
    weights: list = req("list[float]")
    scales: list = req("list[float]")
    rms_deg: dict = req("mapping")              # joint -> RMS (deg): of the fit (below)
    duration: float = req("float")              # predicted (s)
    observed_duration: float = req("float")     # the trials' mean (s)
    loss: float = req("float")
    trials: list = req("list[str]")             # the trials it was identified on
    task: int = opt("int", keep_none=True)
    spread: list = opt("list[float]", finite=False)   # SD of each weight over the bootstrap
    bootstrap: list = opt("list")               # weights identified on each resample
    # how the predictions were fitted: "trials" (each trial from its own start and end,
    # RMS over all trials) or "mean" (one prediction of the mean task against the trials'
    # mean); per_trial: each trial's own fit {trial, rms_deg, duration, observed_duration}
    fit: str = opt("str")
    per_trial: list = opt("list")
    held_out: list = opt("list")                # {trial, rms_deg, duration, observed_duration}
    confirmed: dict = opt("mapping")            # the identified problem solved and checked
    evaluations: int = opt("int")               # inner solves
    iterations: int = opt("int")                # outer iterations
    seconds: float = opt("float")
    executor: str = opt("str")
    steps_per_interval: int = opt("int")
    history: list = opt("list")
    message: str = opt("str")

    def validate(self, source=None):
        if len(self.weights) != len(self.criteria) or len(self.scales) != len(self.criteria):
            self.fail("weights", f"{len(self.weights)} weights and {len(self.scales)} scales "
                      f"for {len(self.criteria)} criteria", source)
        if any(w < -1e-12 for w in self.weights) or abs(sum(self.weights) - 1.0) > 1e-6:
            self.fail("weights", f"must be non-negative and sum to 1, got {self.weights}",
                      source)
        if any(not s > 0 for s in self.scales):
            self.fail("scales", f"must be positive, got {self.scales}", source)
        if not (self.duration > 0 and self.observed_duration > 0):
            self.fail("duration", "durations must be positive", source)

    def shares(self):
        return dict(zip(self.criteria, self.weights))

