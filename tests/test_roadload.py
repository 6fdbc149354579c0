"""The RLS controller closed on an ideal bench, against the paper's transfer functions."""

import math

import numpy as np
import pytest
from scipy import signal

from benchphysics.roadload import RoadLoadParams, RoadLoadSimulator
from benchphysics.testbed import TestBedParams, TestBedPlant
from benchphysics.vehicle import VehicleParams

DT = 1e-3


IDEAL_BENCH = {"dyno_time_constant": 0.0, "meter_sample_rate": 1000.0}


def close_loop(
    rl: RoadLoadParams,
    tb: TestBedParams,
    shaft_torque: np.ndarray,
    brake: float,
    measured: bool = True,
) -> tuple[RoadLoadSimulator, TestBedPlant, np.ndarray]:
    """The RLS on the bench, one step per sample of ``shaft_torque``; returns the dyno speed at
    the end of each step. ``measured``: the controller gets the torque meter's value of the
    previous step, as in the co-simulation; otherwise the true torque of this step. The meter
    reads the first sample at t = 0."""
    rls = RoadLoadSimulator(rl, VehicleParams(), DT)
    bed = TestBedPlant(tb, DT)
    bed.meter.value = float(shaft_torque[0])
    w = np.zeros(len(shaft_torque))
    for k, tp in enumerate(shaft_torque.tolist()):
        td = rls.step(bed.meter.value if measured else tp, bed.omega, brake, 0.0)
        bed.step((k + 1) * DT, tp, td)
        w[k] = bed.omega
    return rls, bed, w


def run_constant_torque(penalty: bool, torque: float, seconds: float, inertia: float = 0.5):
    """Constant shaft torque from rest on a bench with ideal torque measurement."""
    rl = RoadLoadParams(penalty=penalty, t2=0.0, bench_inertia=inertia)
    tb = TestBedParams(inertia=inertia, **IDEAL_BENCH)
    torques = np.full(int(seconds / DT), torque)
    rls, _, w = close_loop(rl, tb, torques, brake=0.0)
    return rls, rls.omega_cm - w[-1]


def test_penalty_leaves_the_first_order_lag_t1_alpha():
    # With the penalty the loop is 1/(T1 s + 1) (Eq. 10): ramp error T1 * alpha in continuous
    # time. The controller aims at the reference for the end of its step (one step ahead of the
    # speed it measured), which takes one step h off that lag: (T1 - h) * alpha.
    torque = 100.0
    rls, err = run_constant_torque(True, torque, 2.0)
    v = VehicleParams()
    f0 = v.mass * v.gravity * v.rolling_coeff * v.wheel_radius / v.final_drive
    alpha = (torque - f0) / v.shaft_inertia  # rad/s^2, aero negligible at low speed
    assert err == pytest.approx((0.01 - DT) * alpha, rel=0.01)


def test_without_penalty_the_ramp_error_is_set_by_the_loop():
    # G_c tracks a ramp with a lag that depends on J: at J = 5 the error after 2 s
    # is much larger than the penalty's T1 * alpha, as Section 4.1 argues.
    _, err_pen = run_constant_torque(True, 100.0, 2.0, inertia=5.0)
    _, err_nopen = run_constant_torque(False, 100.0, 2.0, inertia=5.0)
    assert abs(err_nopen) > 5 * abs(err_pen)


def test_compensation_cancels_a_torque_step_without_speed_error():
    # A measured torque step fed forward with T2 = 0 cancels on the shaft: no dyno speed
    # error while the vehicle model is held by its brake.
    tb = TestBedParams(**IDEAL_BENCH)
    rls, bed, _ = close_loop(RoadLoadParams(t2=0.0), tb, np.full(500, 50.0), brake=1.0)
    assert rls.omega_cm == 0.0  # the full brake holds 50 N*m
    assert abs(bed.omega) < 1e-9


def test_switching_compensation_off_leaves_the_pi_alone():
    rl = RoadLoadParams(compensation=False, penalty=False)
    rls = RoadLoadSimulator(rl, VehicleParams(), DT)
    td = rls.step(80.0, 0.0, 1.0, 0.0)  # vehicle held, no speed error
    assert td == pytest.approx(0.0, abs=1e-12)
    rl = RoadLoadParams(compensation=True, penalty=False, t2=0.0)
    rls = RoadLoadSimulator(rl, VehicleParams(), DT)
    assert rls.step(80.0, 0.0, 1.0, 0.0) == pytest.approx(80.0)


def test_command_limited():
    rl = RoadLoadParams(torque_limit=100.0, t2=0.0, penalty=False)
    rls = RoadLoadSimulator(rl, VehicleParams(), DT)
    assert rls.step(500.0, 0.0, 1.0, 0.0) == 100.0
    assert math.isfinite(rls.torque_command)


RAMP = 450.0  # N*m/s: the driver's fastest press on the 300 N*m motor (docs/tuning.md)


def held_vehicle_torque_ramp(tb: TestBedParams, measured: bool) -> tuple[np.ndarray, np.ndarray]:
    """Shaft torque ramping at RAMP to 150 N*m while the vehicle model is held by its brake
    (w_cm = 0), so the dyno speed is the interference of Tp alone (Fig. 6)."""
    tp = np.minimum(RAMP * np.arange(1500) * DT, 150.0)
    rls, _, w = close_loop(RoadLoadParams(), tb, tp, brake=1.0, measured=measured)
    assert rls.omega_cm == 0.0
    return tp, w


def test_torque_interference_follows_eq12():
    # On the paper's ideal bench (G_d = 1, torque measured without delay) the dyno speed's
    # response to Tp is Eq. 12: w_b/Tp = s/(J s^2 + (Kp + C) s + Ki) * T2 s/(T2 s + 1).
    tp, w = held_vehicle_torque_ramp(TestBedParams(**IDEAL_BENCH), measured=False)
    t = np.arange(len(tp)) * DT
    rl = RoadLoadParams()
    j, c = rl.bench_inertia, rl.bench_damping
    num = np.polymul([1.0, 0.0], [rl.t2, 0.0])
    den = np.polymul([j, rl.kp + c, rl.ki], [rl.t2, 1.0])
    _, ref, _ = signal.lsim((num, den), tp, t)
    # w[k] is the speed at the end of step k, i.e. at t[k + 1].
    assert np.max(np.abs(w[:-1] - ref[1:])) < 0.01 * np.max(ref)
    # Hand-derived plateau while the torque ramps: the uncompensated R * T2 over Kp.
    assert np.max(w) == pytest.approx(RAMP * rl.t2 / rl.kp, rel=0.01)


@pytest.mark.parametrize(
    ("dyno_tau", "rate_hz", "lag"),
    [
        (0.0, 1000.0, 0.02 + DT),  # G_h2 and the co-simulation's one-step delay
        (0.002, 1000.0, 0.02 + DT + 0.002),  # plus the dyno's torque response
        (0.002, 100.0, 0.02 + DT + 0.002 + 0.005),  # plus the 100 Hz hold's mean T_s / 2
    ],
)
def test_each_lag_in_the_torque_path_adds_to_the_ramp_error(dyno_tau, rate_hz, lag):
    # The speed error under a torque ramp is R * tau / Kp with tau the sum of the lags between
    # the shaft torque and the dyno's compensating torque (docs/tuning.md: the launch).
    # The hold's sawtooth peaks below its mean lag's plateau: 3 % allowed.
    tb = TestBedParams(dyno_time_constant=dyno_tau, meter_sample_rate=rate_hz)
    _, w = held_vehicle_torque_ramp(tb, measured=True)
    assert np.max(w) == pytest.approx(RAMP * lag / RoadLoadParams().kp, rel=0.03)
