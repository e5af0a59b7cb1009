"""The modal estimate's JSON document (:meth:`app.dynamics.ema.EmaResult.document`): one
typed definition, from which the API's response model is made."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from ..results import NUMBER, Result, about


@dataclass(frozen=True)
class EstimatedMode(Result):
    """One estimated mode, paired with a damped mode of the model."""

    frequency_hz: float = field(metadata=about("natural frequency |p|/2π, Hz"))
    damping_ratio: float = field(metadata=about("−Re p/|p|"))
    frequency_error: float = field(metadata=about("relative standard deviation of frequency_hz"))
    damping_error: float = field(metadata=about("relative standard deviation of damping_ratio"))
    mac_error: float = field(metadata=about("1 − MAC that the noise leaves on the shape"))
    number: int = field(metadata=about(f"the paired model mode's number: {NUMBER}"))
    model_mode: int = field(
        metadata=about("the model's damped mode it is paired with (1-based, by |p|)")
    )
    model_frequency_hz: float = field(metadata=about("that mode's natural frequency, Hz"))
    mac_model: float = field(metadata=about("MAC with the model's shape at the measured channels"))
    order: int = field(metadata=about("the pLSCF model order (number of poles) it was taken from"))
    shape_real: list[float] = field(metadata=about("shape at the response channels, real part"))
    shape_imag: list[float] = field(metadata=about("imaginary part (unit norm overall)"))


@dataclass(frozen=True)
class NotMatchedPole(Result):
    """A stable pole in the band whose shape pairs with no model mode: a mode the model
    lacks, one these references do not separate from a neighbour, or noise. Listed, not
    paired: it is not part of the snapshot's measured data."""

    frequency_hz: float = field(metadata=about("natural frequency |p|/2π, Hz"))
    damping_ratio: float = field(metadata=about("−Re p/|p|"))
    frequency_error: float = field(metadata=about("relative standard deviation of frequency_hz"))
    damping_error: float = field(metadata=about("relative standard deviation of damping_ratio"))
    nearest_model_mode: int = field(
        metadata=about("the model's damped mode nearest in frequency (1-based, by |p|)")
    )
    nearest_number: int = field(metadata=about(f"that mode's number: {NUMBER}"))
    nearest_frequency_hz: float = field(metadata=about("that mode's natural frequency, Hz"))
    nearest_mac: float = field(metadata=about("MAC of the pole's shape with that mode's shape"))
    best_mac: float = field(metadata=about("the largest MAC with any model mode"))
    order: int = field(metadata=about("the pLSCF model order (number of poles) it was taken from"))


@dataclass(frozen=True)
class StabilisationPoles(Result):
    """Every physical pole of every model order of the stabilisation diagram."""

    order: list[int] = field(metadata=about("model order (number of poles) of each pole"))
    frequency_hz: list[float] = field(metadata=about("natural frequency of each pole, Hz"))
    damping_ratio: list[float] = field(metadata=about("damping ratio of each pole"))
    stable: list[bool] = field(
        metadata=about("stable against the order below: frequency, damping and participation MAC")
    )


@dataclass(frozen=True)
class EmaDocument(Result):
    """The estimate: its modes, ascending in frequency, are the snapshot's measured data."""

    band_hz: list[float] = field(metadata=about("the band fitted, [low, high] Hz"))
    modes: list[EstimatedMode]
    responses: list[str] = field(metadata=about("response channels, e.g. '11+X'"))
    references: list[str] = field(metadata=about("reference (hammer) channels"))
    reconstruction_error: list[list[float]] = field(
        metadata=about("‖H − H_fit‖/‖H‖ in the band, per response (rows) × reference")
    )
    mac: list[list[float]] = field(
        metadata=about("MAC of each estimated mode (rows) with each model damped mode")
    )
    warnings: list[str] = field(
        metadata=about(
            "model modes in the band that no pole matched: merged close pairs (the "
            "references do not separate them) or modes not found"
        )
    )
    stabilisation: StabilisationPoles
    not_matched: list[NotMatchedPole] = field(
        default_factory=list,
        metadata=about(
            "stable poles whose shape pairs with no model mode (MAC at most pair_mac_min "
            "with every mode within the pairing window, or another pole matched it "
            "better), ascending in frequency; not part of the measured data"
        ),
    )

    #: estimates stored before poles were listed as not matched lack the key
    OPTIONAL_KEYS: ClassVar[tuple[str, ...]] = ("not_matched",)
