"""Prescribed motion of the driven (leading) element, as analytic functions
of time.

Pitch theta_0(t) = theta_0 sin(omega t) about a pivot at x_p on the chord
line, counterclockwise positive (a positive angle raises the trailing edge
when the pivot is the leading edge).  Heave of the pivot
h(t) = h_0 sin(omega t + phi), positive up; phi > 0 means heave leads pitch.
omega = 2 pi f.  The pivot has no streamwise motion: in the frame of the
computation the foil's mean position is fixed and the stream U flows in +x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class Pose:
    """State of the driven element at one instant.

    angle, rate, accel : theta_0 [rad], d/dt [rad/s], d2/dt2 [rad/s^2].
    le, le_vel, le_acc : leading-edge position [m], velocity [m/s],
        acceleration [m/s^2] (2-vectors).
    """

    angle: float
    rate: float
    accel: float
    le: np.ndarray
    le_vel: np.ndarray
    le_acc: np.ndarray


@dataclass(frozen=True)
class PitchHeave:
    """Sinusoidal pitch about ``pivot`` [m from the LE] plus heave of the pivot."""

    frequency: float
    pitch_amplitude: float  # rad
    heave_amplitude: float = 0.0  # m
    heave_phase: float = 0.0  # rad
    pivot: float = 0.0  # m, distance of the pivot from the LE along the chord

    @property
    def omega(self) -> float:
        return 2.0 * math.pi * self.frequency

    def pose(self, t: float) -> Pose:
        """Exact pose, velocity and acceleration of the driven element at t.

        With e = (cos theta, sin theta) the chord direction, the LE sits at
        X_LE = X_p - x_p e, so V_LE = V_p - x_p theta' e_perp and
        A_LE = A_p - x_p (theta'' e_perp - theta'^2 e), e_perp = (-sin, cos).
        """
        w = self.omega
        th = self.pitch_amplitude * math.sin(w * t)
        thd = self.pitch_amplitude * w * math.cos(w * t)
        thdd = -self.pitch_amplitude * w * w * math.sin(w * t)
        ph = w * t + self.heave_phase
        h = self.heave_amplitude * math.sin(ph)
        hd = self.heave_amplitude * w * math.cos(ph)
        hdd = -self.heave_amplitude * w * w * math.sin(ph)
        e = np.array([math.cos(th), math.sin(th)])
        ep = np.array([-math.sin(th), math.cos(th)])
        xp = self.pivot
        le = np.array([xp, h]) - xp * e
        le_vel = np.array([0.0, hd]) - xp * thd * ep
        le_acc = np.array([0.0, hdd]) - xp * (thdd * ep - thd * thd * e)
        return Pose(th, thd, thdd, le, le_vel, le_acc)


    def driven_arrays(self, t: np.ndarray):
        """Angle, rate, acceleration [rad, rad/s, rad/s^2] and LE acceleration
        (k, 2) [m/s^2] at the times ``t`` (vectorized :meth:`pose`)."""
        t = np.asarray(t, dtype=float)
        w = self.omega
        th = self.pitch_amplitude * np.sin(w * t)
        thd = self.pitch_amplitude * w * np.cos(w * t)
        thdd = -w * w * th
        hdd = -self.heave_amplitude * w * w * np.sin(w * t + self.heave_phase)
        xp = self.pivot
        c, s = np.cos(th), np.sin(th)
        acc = np.empty((t.size, 2))
        acc[:, 0] = -xp * (thdd * -s - thd * thd * c)
        acc[:, 1] = hdd - xp * (thdd * c - thd * thd * s)
        return th, thd, thdd, acc


@dataclass(frozen=True)
class PlacedPitchHeave(PitchHeave):
    """A :class:`PitchHeave` of a body of a school: its leading edge at rest
    at ``rest`` (x, y) [m] and its whole motion leading by ``phase`` [rad],

        theta(t) = theta_0 sin(2 pi f t + phase),
        h(t) = h_0 sin(2 pi f t + phase + phi),

    i.e. the motion of time t + phase / (2 pi f), moved by ``rest``."""

    phase: float = 0.0  # rad
    rest: tuple[float, float] = (0.0, 0.0)  # m

    def pose(self, t: float) -> Pose:
        p = super().pose(t + self.phase / self.omega)
        return Pose(p.angle, p.rate, p.accel, p.le + np.asarray(self.rest), p.le_vel, p.le_acc)

    def driven_arrays(self, t: np.ndarray):
        return super().driven_arrays(np.asarray(t, dtype=float) + self.phase / self.omega)


def placed_motion(case, rest: tuple[float, float], phase: float) -> PlacedPitchHeave:
    """The case's motion (:func:`motion_of`) at rest position ``rest`` [m]
    with phase lead ``phase`` [rad]."""
    m = motion_of(case)
    return PlacedPitchHeave(frequency=m.frequency, pitch_amplitude=m.pitch_amplitude,
                            heave_amplitude=m.heave_amplitude, heave_phase=m.heave_phase,
                            pivot=m.pivot, phase=phase, rest=(float(rest[0]), float(rest[1])))


def in_inertial_frame(pose: Pose, driven, rate_start: float, rate_end: float):
    """The driven element's pose and a step's driven arrays
    (:meth:`PitchHeave.driven_arrays`) with the leading-edge acceleration
    seen from an inertial frame, a_LE - (dU/dt, 0), where the run's frame
    (the free swimmer's body, which moves in -x at U) accelerates at -dU/dt
    in x; dU/dt [m/s^2] linear across the step from ``rate_start`` to
    ``rate_end``."""
    th, thd, thdd, acc = driven
    acc = acc.copy()
    acc[:, 0] -= np.linspace(rate_start, rate_end, acc.shape[0])
    pushed = replace(pose, le_acc=pose.le_acc - np.array([rate_end, 0.0]))
    return pushed, (th, thd, thdd, acc)


def motion_of(case) -> PitchHeave:
    m = case.motion
    return PitchHeave(frequency=m.frequency, pitch_amplitude=math.radians(m.pitch_amplitude_deg),
                      heave_amplitude=m.heave_amplitude, heave_phase=math.radians(m.heave_phase_deg),
                      pivot=m.pivot * case.foil.chord)


def rigid_te_amplitude(motion, chord: float, samples: int = 2048) -> float:
    """Peak-to-peak vertical excursion [m] of the trailing edge of the same
    foil made rigid, from the prescribed motion (sampled over one period)."""
    # The pose's LE height (PitchHeave.pose: X_LE = X_p - x_p e, the pivot
    # heaving) plus the chord's rise, vectorized over the samples:
    # y_TE = h(t) + (c - x_p) sin theta(t).
    w_t = 2.0 * math.pi * motion.frequency * (np.arange(samples) / (samples * motion.frequency))
    theta = motion.pitch_amplitude * np.sin(w_t)
    y = motion.heave_amplitude * np.sin(w_t + motion.heave_phase) \
        + (chord - motion.pivot) * np.sin(theta)
    return float(np.max(y) - np.min(y))
