"""The benchmark's information tracks: what a policy may read, and which classical controllers it is compared with.

A comparison is made within one track (docs/benchmark.md, "Tracks"). A track fixes the sensors a policy reads
(the env kwargs that switch them on), the classical **baselines** that may appear in its table — controllers that
read those sensors or fewer — and its **reference**: the privileged controller, which also reads the episode's
ground truth. A reference is a row of its own, never a baseline: "does learning beat classical control?" is asked
against the strongest baseline of the track, and "how much is left to learn?" against the reference.

=================  ==========  ====================================================  =========================
track              robot       a policy reads                                        baselines / reference
=================  ==========  ====================================================  =========================
puma-sensorless    PUMA        joint angles, motor speeds, currents, the reference   expert, observer /
                                                                                     privileged,
                                                                                     privileged-observer
puma-wrist         PUMA        the same and the wrist F/T sensor                     expert, observer,
                                                                                     expert-wrist,
                                                                                     wrist-integral /
                                                                                     privileged-wrist,
                                                                                     privileged-integral,
                                                                                     privileged,
                                                                                     privileged-observer
irb140             IRB140      the commanded joints and the wrist F/T sensor         expert, adaptive-stiffness,
                                                                                     jam-aware / privileged
=================  ==========  ====================================================  =========================
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from fpgym.policies.registry import lookup, supports
from fpgym.registration import interface_kind
from fpgym.validation import unknown_choice


@dataclass(frozen=True)
class Track:
    """One information track.

    Attributes:
        name: the track's name (``"puma-wrist"``).
        interface: the robot interface kind it is for (``"drives"``, ``"link"``).
        reads: what a policy of the track reads, in words.
        env_kwargs: the env kwargs that give a policy the track's sensors (a learned policy trains with them).
        baselines: the classical controllers of its tables (each reads the track's sensors or fewer), in the order
            ties go by.
        references: the privileged controllers of the track (its sensors, or fewer, and the episode's ground
            truth): a report takes the best of them per metric (on ``puma-wrist`` the sensorless privileged
            controller is the better one on some nominal episodes, where the wrist loop's noise costs more than it
            gives).
    """

    name: str
    interface: str
    reads: str
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    baselines: tuple[str, ...] = ()
    references: tuple[str, ...] = ("privileged",)

    @property
    def reference(self) -> str:
        """The track's own privileged controller (the first of :attr:`references`)."""
        return self.references[0]

    def baselines_for(self, env_id: str) -> tuple[str, ...]:
        """The track's baselines that apply to ``env_id`` (e.g. ``adaptive-stiffness`` only on the surface tasks)."""
        return tuple(name for name in self.baselines if supports(name, env_id))


TRACKS: tuple[Track, ...] = (
    Track(
        "puma-sensorless",
        "drives",
        "joint angles, motor speeds, motor currents and the planned reference",
        baselines=("expert", "observer"),
        references=("privileged", "privileged-observer"),
    ),
    Track(
        "puma-wrist",
        "drives",
        "the sensorless track's signals and the wrist force/torque sensor",
        MappingProxyType({"wrist_sensor": True}),
        baselines=("expert", "observer", "expert-wrist", "wrist-integral"),
        references=("privileged-wrist", "privileged-integral", "privileged", "privileged-observer"),
    ),
    Track(
        "irb140",
        "link",
        "the commanded joint targets and the wrist force/torque sensor (the IRC5 link's)",
        baselines=("expert", "adaptive-stiffness", "jam-aware"),
        references=("privileged",),
    ),
)
"""Every track (module docstring)."""

BY_NAME: Mapping[str, Track] = MappingProxyType({t.name: t for t in TRACKS})


def track(name: str) -> Track:
    """The track called ``name``.

    Raises:
        ValueError: an unknown name (one line, naming the tracks).
    """
    if name not in BY_NAME:
        raise ValueError(unknown_choice("track", name, tuple(BY_NAME)))
    return BY_NAME[name]


def tracks_for(env_id: str) -> tuple[Track, ...]:
    """The tracks of an id: those of its robot interface."""
    kind = interface_kind(env_id)
    return tuple(t for t in TRACKS if t.interface == kind)


def track_of(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> Track:
    """The track of a policy that acts in ``env_id`` built with ``env_kwargs``: of the id's tracks, the one with the
    most sensors whose env kwargs are all among them (``wrist_sensor=True`` on a PUMA id: ``puma-wrist``)."""
    given = dict(env_kwargs or {})
    fits = [t for t in tracks_for(env_id) if all(given.get(k) == v for k, v in t.env_kwargs.items())]
    return max(fits, key=lambda t: len(t.env_kwargs))


def check_tracks() -> None:
    """Every track's baselines and reference are policies of the registry, classical ones, of the track's
    interface, and the reference is no baseline (a failure names them).

    Raises:
        ValueError: a track that breaks it.
    """
    for t in TRACKS:
        for name in (*t.baselines, *t.references):
            spec = lookup(name)
            if not spec.classical or spec.interface not in (None, t.interface):
                raise ValueError(f"track {t.name}: {name} is not a classical controller of the {t.interface} robots")
        for name in t.references:
            if name in t.baselines or not lookup(name).expert.get("privileged"):
                raise ValueError(f"track {t.name}: its reference {name} must be privileged and no baseline")
        for name in t.baselines:
            if lookup(name).expert.get("privileged"):
                raise ValueError(f"track {t.name}: the privileged {name} cannot be a baseline")


__all__ = ["BY_NAME", "TRACKS", "Track", "check_tracks", "track", "track_of", "tracks_for"]
