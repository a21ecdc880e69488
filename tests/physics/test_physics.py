"""Physics functions against values worked by hand (the arithmetic is written out here)."""

import math

import numpy as np
import pytest

from evenergy.physics import auxiliary, battery, braking, driveline, dynamics, motor

G = 9.80665


def test_forces_at_an_operating_point_relative_wind():
    # Zoe-like car: M = 1468 kg, Cd*A = 0.35*2.14 = 0.749 m^2, rho = 1.2, Crr = 0.0095, factor 1.05
    # v = 20 m/s, a = 0.5 m/s^2, grade 2 deg, head wind 5 m/s
    m, cda, rho, crr, rmf = 1468.0, 0.35 * 2.14, 1.2, 0.0095, 1.05
    v, a, th, vw = 20.0, 0.5, math.radians(2.0), 5.0
    f_i = 1468.0 * 1.05 * 0.5  # 770.7 N
    f_aero = 0.5 * 1.2 * 0.749 * (20.0 + 5.0) ** 2  # 280.875 N
    f_rr = 1468.0 * 9.80665 * 0.0095 * math.cos(th)  # 136.680 N
    f_gr = 1468.0 * 9.80665 * math.sin(th)  # 502.41 N
    assert dynamics.inertia_force(m, a, rmf) == pytest.approx(770.7, rel=1e-12)
    assert dynamics.aero_force(v, vw, cda, rho, dynamics.WIND_RELATIVE) == pytest.approx(280.875, rel=1e-12)
    assert dynamics.rolling_force(m, crr, th) == pytest.approx(f_rr, rel=1e-12)
    assert f_rr == pytest.approx(136.680, abs=1e-3)
    assert dynamics.grade_force(m, th) == pytest.approx(502.41, abs=0.01)
    total = dynamics.road_load_force(v, a, th, m, cda, crr, vw, rho, rmf, wind_model=dynamics.WIND_RELATIVE)
    assert total == pytest.approx(f_i + f_aero + f_rr + f_gr, rel=1e-12)
    # eq. 9: P = F V
    assert dynamics.wheel_power(total, v) == pytest.approx((770.7 + 280.875 + f_rr + f_gr) * 20.0, rel=1e-12)


def test_eq11_as_written_adds_squares_and_ignores_wind_sign():
    cda = 0.749
    # 1/2 * 1.2 * 0.749 * (20^2 + 5^2) = 0.4494 * 425 = 190.995 N
    for vw in (5.0, -5.0):
        assert dynamics.aero_force(20.0, vw, cda, 1.2, dynamics.WIND_PAPER) == pytest.approx(190.995, rel=1e-12)
    # relative airspeed: a 5 m/s tail wind leaves 15 m/s of airspeed: 0.4494 * 225 = 101.115 N
    assert dynamics.aero_force(20.0, -5.0, cda, 1.2, dynamics.WIND_RELATIVE) == pytest.approx(101.115, rel=1e-12)
    # a tail wind faster than the car pushes it: airspeed -5 m/s -> -0.4494 * 25 N
    assert dynamics.aero_force(5.0, -10.0, cda, 1.2, dynamics.WIND_RELATIVE) == pytest.approx(-11.235, rel=1e-12)


def test_functions_broadcast_over_arrays():
    v = np.linspace(0, 30, 7)[:, None]
    m = np.array([1400.0, 1600.0])[None, :]
    f = dynamics.road_load_force(v, 0.0, 0.0, m, 0.7, 0.01)
    assert f.shape == (7, 2)
    np.testing.assert_allclose(f[0], m[0] * G * 0.01)


def test_interval_energy_is_the_exact_integral():
    # v(t) = 10 + 2 t over 1 s, flat, no wind, paper drag: E = 1/2 M (12^2 - 10^2) + q int v^3 dt + M g Crr d
    m, cda, crr = 1500.0, 0.7, 0.01
    q = 0.5 * 1.2 * cda
    int_v3 = ((12.0**4) - (10.0**4)) / (4 * 2.0)  # int_0^1 (10+2t)^3 dt = (12^4 - 10^4) / 8 = 1342
    e_hand = 0.5 * m * (144.0 - 100.0) + q * int_v3 + m * G * crr * 11.0
    e = dynamics.interval_mech_energy(10.0, 2.0, 1.0, 0.0, m, cda, crr, 0.0, 1.2, 1.0, dynamics.WIND_PAPER)
    assert e == pytest.approx(e_hand, rel=1e-12)


def test_adhesion_limit_and_braking_split():
    # eq. 2: 0.8 * 1468 kg * g = 11 516.93 N
    assert braking.max_braking_force(1468.0, 0.8) == pytest.approx(0.8 * 1468.0 * 9.80665)
    regen, fric = braking.split_braking(-30_000.0, 20_000.0)
    assert (regen, fric) == (pytest.approx(-20_000.0), pytest.approx(10_000.0))
    regen, fric = braking.split_braking(-5_000.0, 20_000.0)
    assert (regen, fric) == (pytest.approx(-5_000.0), pytest.approx(0.0))
    regen, fric = braking.split_braking(12_000.0, 20_000.0)  # traction passes through
    assert (regen, fric) == (pytest.approx(12_000.0), pytest.approx(0.0))
    # fade: 0 below 5 km/h, 1 above 15 km/h, half way at 10 km/h
    np.testing.assert_allclose(
        braking.regen_fade(np.array([1, 5, 10, 15, 30]) / 3.6, 5 / 3.6, 15 / 3.6), [0, 0, 0.5, 1, 1], atol=1e-12
    )


def test_driveline_both_directions():
    # traction: 10 kW at the wheels needs 10 000 / 0.97 = 10 309.28 W at the shaft
    assert driveline.motor_shaft_power(10_000.0, 0.97) == pytest.approx(10_309.278, abs=1e-3)
    # regeneration: -10 kW at the wheels gives -9 700 W at the shaft
    assert driveline.motor_shaft_power(-10_000.0, 0.97) == pytest.approx(-9_700.0)
    assert driveline.wheel_power_from_shaft(driveline.motor_shaft_power(-4321.0, 0.9), 0.9) == pytest.approx(-4321.0)
    # eq. 7: 20 m/s on a 0.3105 m wheel through 9.32:1 -> 600.32 rad/s at the motor
    assert driveline.motor_speed(20.0, 0.3105, 9.32) == pytest.approx(20.0 / 0.3105 * 9.32)


def test_motor_envelope_and_parametric_map():
    t_max, p_max, w_max = 220.0, 65_000.0, 11_000 * math.pi / 30
    w_base = p_max / t_max  # 295.45 rad/s
    assert motor.max_torque(100.0, t_max, p_max, w_max) == pytest.approx(220.0)
    assert motor.max_torque(2 * w_base, t_max, p_max, w_max) == pytest.approx(110.0)
    assert motor.max_torque(w_max * 1.01, t_max, p_max, w_max) == 0.0
    assert motor.torque_demand(0.5, 100.0, t_max, p_max, w_max) == pytest.approx(110.0)  # eq. 3
    lm = motor.parametric_loss_map(t_max, p_max, w_max, 0.95)
    # best efficiency over the envelope equals the stated peak (searched here on an independent grid)
    tt, ww = np.meshgrid(np.linspace(1, t_max, 300), np.linspace(5, w_max, 300), indexing="ij")
    inside = tt <= np.minimum(t_max, p_max / ww)
    p = tt * ww
    eta = p / (p + lm.loss(tt, ww))
    assert eta[inside].max() == pytest.approx(0.95, abs=2e-3)
    assert eta[inside].max() <= 0.95 + 1e-9 + 2e-3
    # generating returns less than the shaft power; no loss at standstill
    pe = lm.electric_power(-50.0, 400.0)
    assert -50.0 * 400.0 < pe < 0
    assert lm.loss(0.0, 0.0) == pytest.approx(0.0)


def test_motor_map_from_csv(tmp_path):
    rpm = np.array([0, 2000, 4000, 8000, 11000])
    tq = np.array([0, 50, 100, 220])
    rows = ["speed_rpm,torque_nm,efficiency"]
    for r in rpm:
        for t in tq:
            rows.append(f"{r},{t},0.9")
    f = tmp_path / "map.csv"
    f.write_text("\n".join(rows))
    lm = motor.load_efficiency_csv(f)
    # constant 90 %: motoring loss = P (1/0.9 - 1); generating loss = |P| (1 - 0.9)
    w = 4000 * math.pi / 30
    assert lm.loss(100.0, w) == pytest.approx(100 * w * (1 / 0.9 - 1), rel=1e-9)
    assert lm.loss(-100.0, w) == pytest.approx(100 * w * 0.1, rel=1e-9)


def test_battery_current_voltage_and_limit():
    # OCV 360 V, R 0.1 ohm, 30 kW: I = (360 - sqrt(360^2 - 4*0.1*30000)) / (2*0.1) = 85.355 A
    i_hand = (360.0 - math.sqrt(360.0**2 - 4 * 0.1 * 30_000.0)) / 0.2
    i, ok = battery.current_from_power(30_000.0, 360.0, 0.1)
    assert ok and i == pytest.approx(i_hand, rel=1e-12)
    v = battery.terminal_voltage(360.0, i, 0.1)
    assert v * i == pytest.approx(30_000.0, rel=1e-12)
    assert battery.joule_loss(i, 0.1) == pytest.approx(i_hand**2 * 0.1)
    # charging: negative power, negative current, voltage above OCV
    i, ok = battery.current_from_power(-20_000.0, 360.0, 0.1)
    assert ok and i < 0 and battery.terminal_voltage(360.0, i, 0.1) > 360.0
    # beyond OCV^2/(4R) = 324 kW there is no solution: flagged
    assert battery.max_discharge_power(360.0, 0.1) == pytest.approx(324_000.0)
    _, ok = battery.current_from_power(330_000.0, 360.0, 0.1)
    assert not ok
    # eq. 4-6 for a 96s2p pack of 3.7 V, 1.6 mOhm cells; 72 A for 1 h from a 72 Ah pack empties it
    assert battery.pack_ocv(3.7, 96) == pytest.approx(355.2)
    assert battery.pack_resistance(0.0016, 96, 2) == pytest.approx(0.0768)
    assert battery.soc_step(1.0, 72.0, 3600.0, 72.0) == pytest.approx(0.0)
    # eq. 5: 2 strings of 36 A cells carry 72 A; a cell (36 A, 36 Ah) and the pack (72 A, 72 Ah) lose the
    # same 10 % of charge in 6 min
    assert battery.pack_current(36.0, 2) == pytest.approx(72.0)
    cell = battery.soc_step(0.5, 36.0, 360.0, 36.0)
    assert cell == pytest.approx(0.4) and battery.soc_step(0.5, battery.pack_current(36.0, 2), 360.0, 72.0) == cell


def test_auxiliary_and_hvac():
    # eq. 8: 250 W at 12 V through 92 % DC/DC and 95 % 12 V battery -> 286.04 W
    assert auxiliary.aux_power(250.0, 0.92, 0.95) == pytest.approx(250 / (0.92 * 0.95))
    args = (18.0, 24.0, 180.0, 110.0, 4000.0, 2500.0)
    assert auxiliary.hvac_power(20.0, *args) == 0.0
    assert auxiliary.hvac_power(0.0, *args) == pytest.approx(180 * 18)  # 3240 W heating
    assert auxiliary.hvac_power(35.0, *args) == pytest.approx(110 * 11)  # 1210 W cooling
    assert auxiliary.hvac_power(-30.0, *args) == pytest.approx(4000.0)  # capped
