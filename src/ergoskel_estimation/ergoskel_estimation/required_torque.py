"""Required hip torque, spring share and the motor's torque command (BRIEF stage 5).

Per side of the device (the seed's Eq. 2 halves the L5/S1 moment between the
two hip units; this stack simulates the right one):

    tau_1 = 0.5 g (UBW * CTM * sin(theta) + W * HD)     UBW = 0.48 BW, CTM = 0.23 HT
    tau_2 = k * alpha + preload                          (torsion spring, Eq. 3)
    tau*  = assist * w(theta) * (tau_1 - tau_2)          (what the motor must add)

theta is torso flexion from vertical and alpha hip flexion, both in radians,
0 upright. The seed's pseudo code multiplies the load term by sin(theta) as
well; HD is already the *horizontal* lever arm of the load, so multiplying it
by sin(theta) again would count the flexion twice. This module does not.

``w`` is the engagement weight: 0 while the torso is within
``engage_start_rad`` of upright (the seed's "torso > 85 deg from horizontal"
rule, so the motor never pushes a standing wearer forward), rising as a C1
smoothstep to 1 at ``engage_full_rad`` so the motor is not switched in by a
step (the seed's two error peaks at engagement). With 0 <= assist <= 1 and
tau_1, tau_2 >= 0 the device's net torque, tau_2 + tau*, is never a flexing one.

Any non-finite input gives a zero command: an unknown load position is no
reason to push on a person.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ergoskel_common.params import param

G_M_PER_S2 = 9.81  # the seed's g


@dataclasses.dataclass(frozen=True)
class TorqueParams:
    """Wearer, load, spring and assist settings (ROS node name ``required_torque``)."""

    body_mass_kg: float = param(
        78.0, unit='kg', low=30.0, high=200.0,
        doc='wearer body mass BW (50th-percentile male, the seed sized the device for it)')
    height_m: float = param(1.75, unit='m', low=1.2, high=2.2, doc='wearer stature HT')
    load_mass_kg: float = param(
        10.0, unit='kg', low=0.0, high=50.0,
        doc='load handled in the task, W in Eq. 2.1 (applied throughout, as in the seed)')
    upper_body_mass_fraction: float = param(
        0.48, unit='1', low=0.3, high=0.7, doc='UBW / BW (seed pseudo code 3.1.1)')
    trunk_com_height_fraction: float = param(
        0.23, unit='1', low=0.1, high=0.4,
        doc='CTM / HT, L5/S1 to upper-body centre of mass (seed pseudo code 3.1.2)')
    spring_k_nm_per_rad: float = param(
        20.0, unit='N.m/rad', low=0.0, high=500.0,
        doc='torsion spring rate k (Eq. 3); chosen so the spring carries about a third '
            'of a deep stoop')
    spring_preload_nm: float = param(0.0, unit='N.m', low=0.0, high=100.0,
                                     doc='spring preload at zero hip flexion')
    assist_percent: float = param(100.0, unit='%', low=0.0, high=100.0,
                                  doc='share of (tau_1 - tau_2) the motor adds')
    engage_start_rad: float = param(
        math.radians(5.0), unit='rad', low=0.0, high=math.radians(45.0),
        doc='torso flexion below which the motor command is zero (seed: 85 deg from horizontal)')
    engage_full_rad: float = param(
        math.radians(15.0), unit='rad', low=math.radians(1.0), high=math.radians(60.0),
        doc='torso flexion at which the motor command is fully engaged')

    def check(self) -> str | None:
        if self.engage_full_rad <= self.engage_start_rad:
            return (f'engage_full_rad ({self.engage_full_rad:.4f}) must exceed '
                    f'engage_start_rad ({self.engage_start_rad:.4f})')
        return None


def body_torque_nm(torso_flexion_rad, hd_m, p: TorqueParams):
    """tau_1 [N.m]: the hip moment of one side needed to hold the trunk and load."""
    ubw_kg = p.upper_body_mass_fraction * p.body_mass_kg
    ctm_m = p.trunk_com_height_fraction * p.height_m
    return 0.5 * G_M_PER_S2 * (ubw_kg * ctm_m * np.sin(torso_flexion_rad)
                               + p.load_mass_kg * np.asarray(hd_m, dtype=float))


def spring_torque_nm(hip_flexion_rad, p: TorqueParams):
    """tau_2 [N.m]: torsion-spring torque at the given hip flexion."""
    return p.spring_k_nm_per_rad * np.asarray(hip_flexion_rad, dtype=float) + p.spring_preload_nm


def engagement(torso_flexion_rad, p: TorqueParams):
    """Engagement weight in [0, 1]: a smoothstep over [engage_start, engage_full]."""
    s = np.clip((np.asarray(torso_flexion_rad, dtype=float) - p.engage_start_rad)
                / (p.engage_full_rad - p.engage_start_rad), 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def command_torque_nm(body_nm, spring_nm, torso_flexion_rad, p: TorqueParams):
    """tau* [N.m]: the motor's torque setpoint; 0 where any input is not finite."""
    tau = (p.assist_percent / 100.0) * engagement(torso_flexion_rad, p) * (
        np.asarray(body_nm, dtype=float) - spring_nm)
    return np.where(np.isfinite(tau), tau, 0.0)
