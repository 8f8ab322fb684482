"""`coefficients_absorbing`: a vehicle whose coefficients carry the extensions' physical terms and lag flies as the
vehicle with them (the identified model from one log, `pipeline.diagnose.structure.identify_structure`)."""
import numpy as np

from pipeline.manoeuvres import yoyo_manoeuvre
from pipeline.simulate import DEFAULT_FORCED_STATES, simulate
from pipeline.vehicle.extensions import NEUTRAL, ModelExtensions, coefficients_absorbing
from pipeline.vehicle.model import STATE_INDEX


def test_the_absorbed_coefficients_fly_as_the_extensions_did(tethys):
    rng = np.random.default_rng(20261217)
    extensions = ModelExtensions(buoyancy_offset=rng.uniform(-0.5, 0.5), cg_x_offset=rng.uniform(-0.002, 0.002),
                                 pitch_damping_scale=rng.uniform(0.5, 2.0), lift_slope_scale=rng.uniform(0.5, 2.0),
                                 elevator_lag=rng.uniform(0.1, 1.0))
    manoeuvre = yoyo_manoeuvre(tethys.coefficients, 600.0, 0.4)
    run = lambda vehicle, e: simulate(vehicle, manoeuvre.controls, manoeuvre.measured[0], extensions=e,  # noqa: E731
                                      measured=manoeuvre.measured, forced_states=DEFAULT_FORCED_STATES)
    with_extensions = run(tethys, extensions)
    carried = run(tethys.replace(**coefficients_absorbing(tethys.coefficients, extensions.as_dict())), NEUTRAL)
    without = run(tethys, NEUTRAL)
    theta, z = STATE_INDEX["theta"], STATE_INDEX["z"]
    moved = np.max(np.abs(with_extensions[:, theta] - without[:, theta]))
    assert moved > np.radians(0.5), f"the extensions {extensions} move pitch by only {np.degrees(moved):.3f} deg"
    # the buoyancy offset enters rho, which the fins' dynamic pressure also holds: 0.05 % per 0.1 kg
    np.testing.assert_allclose(carried[:, theta], with_extensions[:, theta], atol=0.01 * moved)
    moved_z = np.max(np.abs(with_extensions[:, z] - without[:, z]))
    np.testing.assert_allclose(carried[:, z], with_extensions[:, z], atol=0.05 * moved_z)
