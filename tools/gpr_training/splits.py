"""The validation split of a training run, one rule for both networks: whole sequences, the last of each site."""

from __future__ import annotations

from collections.abc import Sequence


def validation_sequences(names: Sequence[str], sites: Sequence[str], per_site: int) -> list[str]:
    """The sequences held out whole for validation: per site the last ``per_site`` of ``names`` (in their order),
    but never all of a site's (at most all but one). ``sites[i]`` is the site of ``names[i]``.

    Whole sequences, not the tails of every sequence: a held-out subsurface is what a network meets on a new site.
    """
    out: list[str] = []
    if per_site <= 0:
        return out
    for site in dict.fromkeys(sites):
        mine = [n for n, s in zip(names, sites, strict=True) if s == site]
        out += mine[len(mine) - min(per_site, len(mine) - 1):] if len(mine) > 1 else []
    return out
