"""A row of the report's claims table, and its verdicts (shared by the claims modules)."""

from dataclasses import dataclass, field

#: Figure 7's inclination (the paper's 23.75 deg): its case, and the monotone band's test.
FIG7_THETA = 23.75

REPRODUCED, NOT_REPRODUCED, CORRECTED = "reproduced", "not reproduced", "corrected"


@dataclass(frozen=True)
class Claim:
    """One row of the claims table."""

    claim: str
    paper: str
    granflow: str
    verdict: str
    reason: str
    #: the measured numbers behind ``granflow`` (for tests and the CSV), by name
    values: dict = field(default_factory=dict)
    #: the part of the report the row belongs to ("" for the paper's own claims,
    #: FULL_VELOCITY for the full model's velocity)
    section: str = ""


#: :attr:`Claim.section` of the full model's rows.
FULL_VELOCITY = "full velocity"
