"""The four planners of the ablation: which CAFE-AD modules a model uses."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Variant:
    """A planner variant.

    Attributes:
        name: registry key.
        apt: the encoder prunes tokens (APT-Encoder) in the augmented training pass.
        csfi: a scenario classifier is trained and CSFI interpolates features after warm-up;
            the planner loss is then (L(E) + L(E')) / 2.
    """

    name: str
    apt: bool
    csfi: bool

    @property
    def two_pass(self) -> bool:
        """Training computes L(E) unpruned and L(E') on the pruned / interpolated pass."""
        return self.csfi


PLUTO = Variant("pluto", apt=False, csfi=False)
APT = Variant("apt", apt=True, csfi=False)
CSFI = Variant("csfi", apt=False, csfi=True)
CAFE = Variant("cafe", apt=True, csfi=True)

VARIANTS: dict[str, Variant] = {v.name: v for v in (PLUTO, APT, CSFI, CAFE)}


def get_variant(name: str) -> Variant:
    """The variant called ``name``; ValueError naming the known ones otherwise."""
    try:
        return VARIANTS[name]
    except KeyError:
        raise ValueError(f"unknown model variant {name!r} (known: {', '.join(VARIANTS)})") from None
