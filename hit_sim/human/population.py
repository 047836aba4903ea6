"""A generated population of simulated people, beside the five profiles (s1-s5).

A person of the population is named ``pop<seed>-<index>`` (``pop0-017``) and made from that
name alone, so a scenario, a sweep or an environment's pool can name any of them and get the
same person everywhere. Each profile parameter is drawn independently and log-normally: its
median is the geometric mean of s1-s5's values and its log-spread their logs' standard
deviation (the five profiles taken as a sample of people; correlations between parameters are
not modelled), clipped to the parameter's range. The task-order habit: a direction, +1 or -1
alike, and a consistency uniform in [0, 3] (chosen: from no habit to the habit's first part
first in 95 % of trials). The random stream is NumPy's, seeded with (this module's salt, seed,
index).
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import fields

import numpy as np

from hit_sim.errors import ConfigError
from hit_sim.human.subjects import SUBJECTS, SubjectProfile
from hit_sim.registry import SUBJECTS as SUBJECT_REGISTRY

NAME = re.compile(r"pop(\d{1,9})-(\d{1,6})")
# Seeds the population's streams apart from every trial's: the first 4 bytes of the SHA-256 of its name.
SALT = int.from_bytes(hashlib.sha256(b"hit_sim.human.population").digest()[:4], "big")
MAX_CONSISTENCY = 3.0  # the habit's consistency is uniform in [0, 3] (chosen)


SPLIT_SHARE = 5  # one person in five is a test person, one in five a validation person (chosen: 60/20/20)


def person_split(name: str) -> str:
    """The split of a person, decided by its name alone: the first 8 bytes of its SHA-256, as an
    integer, modulo 5: 0 test, 1 validation, the rest train. A person keeps its split as a
    population grows (the built-in s1 and s3 are test people)."""
    k = int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "big") % SPLIT_SHARE
    return "test" if k == 0 else "validation" if k == 1 else "train"


def parse(name: str) -> tuple[int, int] | None:
    """(seed, index) of a population name in its one spelling (``pop0-017``: no leading zeros in the
    seed, the index zero-padded to 3 digits), None for any other name: ``pop0-17`` is not the same
    person under another name (a split is decided by the name)."""
    m = NAME.fullmatch(name) if isinstance(name, str) else None
    if not m:
        return None
    seed, index = int(m.group(1)), int(m.group(2))
    return (seed, index) if person_name(seed, index) == name else None


def person_name(seed: int, index: int) -> str:
    return f"pop{int(seed)}-{int(index):03d}"


def _spread() -> dict[str, tuple[float, float]]:
    """(mean, std) of the log of each varied parameter over s1-s5."""
    out = {}
    for f in fields(SubjectProfile):
        if f.name == "name" or f.metadata.get("per_person"):
            continue
        logs = np.log([getattr(p, f.name) for p in SUBJECTS.values()])
        out[f.name] = (float(logs.mean()), float(logs.std(ddof=1)))
    return out


def person(seed: int, index: int) -> SubjectProfile:
    """The population's person ``index`` of ``seed`` (its name :func:`person_name`)."""
    if not (0 <= seed < 10**9 and 0 <= index < 10**6):
        raise ConfigError(f"population person (seed {seed}, index {index}): expected 0 <= seed < 1e9 and "
                          "0 <= index < 1e6")
    rng = np.random.default_rng([SALT, int(seed), int(index)])
    values: dict[str, float] = {}
    meta = {f.name: f.metadata for f in fields(SubjectProfile)}
    for name, (mu, sd) in _spread().items():
        lo, hi = meta[name]["lo"], meta[name]["hi"]
        values[name] = float(np.clip(math.exp(mu + sd * rng.standard_normal()), lo, hi))
    values["order_direction"] = 1.0 if rng.random() < 0.5 else -1.0
    values["order_consistency"] = float(rng.uniform(0.0, MAX_CONSISTENCY))
    return SubjectProfile(name=person_name(seed, index), **values)


def population(seed: int, n: int) -> tuple[SubjectProfile, ...]:
    """The first ``n`` people of the population ``seed``."""
    return tuple(person(seed, i) for i in range(n))


def population_names(seed: int, n: int) -> tuple[str, ...]:
    """The names of :func:`population`'s people, for a scenario, a sweep's grid or an environment's pool."""
    return tuple(person_name(seed, i) for i in range(n))


def resolve(name: str) -> SubjectProfile | None:
    """The person a population name stands for, None for any other name."""
    key = parse(name)
    return None if key is None else person(*key)


SUBJECT_REGISTRY.add_resolver(resolve, "a generated person pop<seed>-<index>")

__all__ = ["MAX_CONSISTENCY", "SPLIT_SHARE", "parse", "person_split", "person", "person_name", "population", "population_names", "resolve"]
