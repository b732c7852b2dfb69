import math

import pytest

from iadsim import nondim, presets
from iadsim.errors import InputError
from iadsim.vehicle import Interface


def test_kappa_hat_denominator_by_hand():
    # -C_m,alpha,comb (S+S') d' = 0.2007*15.9*4.5 + 0.3881*65.5*10.18
    #                          = 14.3601 + 258.7812 = 273.1413 m^3/rad.
    vehicle = presets.paper_vehicle()
    assert -nondim.combined_moment_slope_area_length(vehicle, 5.0) == pytest.approx(
        0.2007 * 15.9 * 4.5 + 0.3881 * 65.5 * 10.18, rel=1e-9)
    joint = nondim.interface_from_hats(vehicle, 1.0, 0.0, 1000.0, 5.0)
    assert joint.kappa_nm_per_rad == pytest.approx(273.1413 * 1000.0, rel=2e-7)


def test_eta_hat_uses_the_paper_effective_inertia():
    vehicle = presets.paper_vehicle()
    i_eff = 2863.0 * 294.0 / (2863.0 + 294.0)  # eq 27 simplified by hand
    assert nondim.effective_inertia(vehicle) == pytest.approx(i_eff, rel=1e-14)
    joint = nondim.interface_from_hats(vehicle, 3.0, 2.0, 1825.0, 5.0)
    assert joint.eta_nms_per_rad == pytest.approx(2 * 2 * math.sqrt(joint.kappa_nm_per_rad * i_eff))


@pytest.mark.parametrize("kappa_hat,eta_hat", [(1e-3, 2.0), (3.0, 0.05), (1000.0, 2.0),
                                               (0.0, 0.0), (17.0, 0.0)])
def test_hats_round_trip(kappa_hat, eta_hat):
    vehicle = presets.paper_vehicle()
    joint = nondim.interface_from_hats(vehicle, kappa_hat, eta_hat, 1477.0, 4.5)
    back = nondim.hats_from_interface(vehicle, joint, 1477.0, 4.5)
    assert back == pytest.approx((kappa_hat, eta_hat), rel=1e-12, abs=1e-15)


def test_case_reference_dynamic_pressure():
    # q0 = 0.5 rho(20 km) (M a(20 km))^2 for each case.
    for name, mach in (("free-flight", 5.0), ("constant-velocity", 4.5)):
        env = presets.environment(presets.case_environment(name))
        q0, mach0 = presets.initial_flight_condition(env, presets.case(name))
        rho = 0.0216 * math.exp(-20000.0 / 9760.0) if name == "free-flight" else 2.78e-3
        a = env.atmosphere.speed_of_sound(20000.0)
        assert mach0 == mach
        assert q0 == pytest.approx(0.5 * rho * (mach * a) ** 2, rel=1e-6)


def test_negative_hats_are_rejected():
    vehicle = presets.paper_vehicle()
    with pytest.raises(InputError, match="kappa_hat"):
        nondim.interface_from_hats(vehicle, -1.0, 2.0, 1000.0, 5.0)
    with pytest.raises(InputError, match="kappa_nm_per_rad"):
        Interface(-1.0, 0.0)
