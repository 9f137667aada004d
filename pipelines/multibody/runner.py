"""One gimbal angle: simulate on the plate and on the rigid base, extract the W harmonics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cmg import CMGParams

from .fft import Record, harmonic_amplitude, select_record
from .model import IntegrationSettings, TimeHistory, simulate
from .plate_body import PlateSuperelement

__all__ = ["AngleResult", "angle_result", "run_angle"]


@dataclass(frozen=True)
class AngleResult:
    """Multibody amplitudes at W for one gimbal angle (complex [6] each; plate axes).

    flexible_plate_load: the plate load from the superelement equations (a
    check of the joint reaction ``flexible_load``); spin_deviation: max
    |spin rate - W| / W over both records; wall_s: integration time per run [s].
    """

    theta_deg: float
    flexible_load: NDArray[np.complex128]
    flexible_accel: NDArray[np.complex128]
    flexible_plate_load: NDArray[np.complex128]
    rigid_load: NDArray[np.complex128]
    record: Record
    spin_deviation: float
    wall_s: dict[str, float]


def _spin_deviation(h: TimeHistory, rec: Record, w: float) -> float:
    return float(np.max(np.abs(h.spin_rate[rec.start : rec.stop] - w)) / w)


def angle_result(
    params: CMGParams, theta_deg: float, flex: TimeHistory, rigid: TimeHistory, settings: IntegrationSettings
) -> AngleResult:
    """The W harmonics of the flexible-plate and rigid-base runs at gimbal angle theta [deg]
    (:func:`.fft.harmonic_amplitude` with ``settings.window``)."""
    w = params.spin_rad_s
    rec = select_record(flex.t, w, settings.settle_s)
    win = settings.window
    if rigid.t.size != flex.t.size:
        raise RuntimeError("flexible and rigid runs returned different sample counts")
    return AngleResult(
        theta_deg=float(theta_deg),
        flexible_load=harmonic_amplitude(flex.t, flex.load, w, rec, win),
        flexible_accel=harmonic_amplitude(flex.t, flex.accel, w, rec, win),
        flexible_plate_load=harmonic_amplitude(flex.t, flex.plate_load, w, rec, win),
        rigid_load=harmonic_amplitude(rigid.t, rigid.load, w, rec, win),
        record=rec,
        spin_deviation=max(_spin_deviation(flex, rec, w), _spin_deviation(rigid, rec, w)),
        wall_s={"flexible": flex.wall_s, "rigid": rigid.wall_s},
    )


def run_angle(
    params: CMGParams, theta_deg: float, plate: PlateSuperelement, settings: IntegrationSettings
) -> AngleResult:
    """Both runs at gimbal angle theta [deg], one after the other, and their W harmonics."""
    th = np.deg2rad(theta_deg)
    flex = simulate(params, th, plate, settings)
    rigid = simulate(params, th, None, settings)
    return angle_result(params, theta_deg, flex, rigid, settings)
