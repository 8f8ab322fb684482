"""A log's science CTD (`CTD_NeilBrown` / `CTD_Seabird`) → the state table's temperature and salinity → the in-situ
density that the buoyancy uses (`pipeline.seawater`, `pipeline.mission_data.density_volume`)."""
from __future__ import annotations

import numpy as np
import pytest

from pipeline.archive import build_tables, read_log, write_lrauv_nc4
from pipeline.errors import ArchiveError
from pipeline.mission_data import density_volume
from pipeline.seawater import in_situ_density

T0 = 1_378_995_303.0  # [s since 1970]


def ctd_log(path, rng: np.random.Generator, *, group: str = "CTD_NeilBrown", temperature_unit: str = "Celsius"):
    """Ten minutes of a yo-yo between 10 and 60 m through a thermocline drawn by ``rng``; the CTD at 1 Hz."""
    slow, ctd = np.arange(0.0, 600.0, 0.4), np.arange(0.0, 600.0, 1.0)
    depth = lambda t: 35.0 - 25.0 * np.cos(2 * np.pi * t / 300.0)  # noqa: E731
    centre, width = rng.uniform(25.0, 45.0), rng.uniform(4.0, 12.0)
    warm, cold = rng.uniform(14.0, 19.0), rng.uniform(9.0, 12.0)
    temperature = lambda t: cold + (warm - cold) * 0.5 * (1 - np.tanh((depth(t) - centre) / width))  # noqa: E731
    salinity = rng.uniform(33.2, 34.0)
    variables = {
        "depth": (T0 + slow, depth(slow), "m"),
        "platform_pitch_angle": (T0 + slow, 0.1 * np.sin(slow / 20.0), "radian"),
        "ElevatorServo/platform_elevator_angle": (T0 + slow, 0.02 * np.sin(slow / 15.0), "radian"),
        "MassServo/platform_mass_position": (T0 + slow, np.full(slow.size, 0.004), "m"),
        f"{group}/sea_water_temperature": (T0 + ctd, temperature(ctd), temperature_unit),
        f"{group}/sea_water_salinity": (T0 + ctd, np.full(ctd.size, salinity), "PSU"),
    }
    write_lrauv_nc4(path, variables, attrs={"vehicle": "tethys"})
    return depth, temperature, salinity


@pytest.mark.parametrize("group, seed", [("CTD_NeilBrown", 1), ("CTD_Seabird", 2)])
def test_the_ctd_reaches_the_state_table_and_gives_the_density(tmp_path, tethys, group, seed):
    rng = np.random.default_rng(seed)
    path = tmp_path / "201309121415_201309121425.nc4"
    depth, temperature, salinity = ctd_log(path, rng, group=group)
    tables = build_tables(read_log(path))
    state = tables.state
    assert tables.metadata["units"]["state"]["temperature"] == "degC"
    assert tables.metadata["sources"]["state"]["temperature"].startswith(f"{group}/sea_water_temperature")
    logged = np.isfinite(state["temperature"]) & (state["time"] > T0 + 2.0) & (state["time"] < T0 + 598.0)
    tau = state["time"][logged].to_numpy() - T0
    # 1 Hz samples interpolated onto the 0.4 s grid: the thermocline is resolved to a few hundredths of a degree.
    np.testing.assert_allclose(state["temperature"][logged], temperature(tau), atol=0.05)
    np.testing.assert_allclose(state["salinity"][logged], salinity, atol=1e-9)
    assert state["valid"].sum() > 0.9 * len(state)
    vc = tethys.coefficients
    rho = in_situ_density(state["temperature"].to_numpy(), state["salinity"].to_numpy(), state["z"].to_numpy(),
                          vc.rho, vc.g)
    change = density_volume(tethys, state["temperature"].to_numpy(), state["salinity"].to_numpy(), state["z"].to_numpy())
    # the buoyancy the volume stands for is the density's departure from the vehicle's ballast density, in the
    # file's density; none where the CTD has no sample
    measured = np.isfinite(rho)
    np.testing.assert_allclose(change[measured] * vc.rho, vc.volume * (rho[measured] - vc.ballast_density),
                               rtol=1e-9, atol=1e-12)
    assert (change[~measured] == 0.0).all() and (~measured).sum() < 10
    assert np.ptp(rho[np.isfinite(rho)]) > 0.3  # the thermocline moves the density by tenths of a kg/m3


def test_sea_water_density_matches_the_check_values_of_the_equation_of_state():
    # UNESCO (1981) / Millero and Poisson: 1028.106 kg/m3 at S 35, 0 degC, and 1023.343 at 25 degC, both at the
    # surface; TEOS-10 reproduces them within 0.005 kg/m3.
    rho = in_situ_density(np.array([0.0, 25.0]), np.array([35.0, 35.0]), np.zeros(2), 1025.0, 9.80665)
    np.testing.assert_allclose(rho, [1028.106, 1023.343], atol=0.005)
    deeper = in_situ_density(np.array([10.0, 10.0]), np.array([35.0, 35.0]), np.array([0.0, 100.0]), 1025.0, 9.80665)
    assert 0.40 < deeper[1] - deeper[0] < 0.50  # sea water's compressibility: about 0.45 kg/m3 per 100 m


def test_the_same_water_gives_the_same_buoyancy_on_logs_flown_over_different_depths(tethys):
    """Two logs of one vehicle in one water column, a shallow yo-yo and a deep one (envelopes drawn): where they
    pass the same depth, the buoyancy the density stands for is the same. Relative to each log's median density
    it was not, by the volume times the medians' difference."""
    rng = np.random.default_rng(20261222)
    centre, width, warm, cold, salinity = (rng.uniform(25, 45), rng.uniform(4, 12), rng.uniform(14, 19),
                                           rng.uniform(9, 12), rng.uniform(33.2, 34.0))
    column = lambda z: cold + (warm - cold) * 0.5 * (1 - np.tanh((z - centre) / width))  # noqa: E731
    shared = rng.uniform(centre - width, centre + width)
    shallow = np.append(np.linspace(2.0, centre, 200), shared)
    deep = np.append(np.linspace(centre, rng.uniform(80.0, 150.0), 200), shared)
    change = [density_volume(tethys, column(z), np.full(z.size, salinity), z)[-1] for z in (shallow, deep)]
    assert abs(np.median(column(shallow)) - np.median(column(deep))) > 1.0  # the medians' water differs
    assert change[0] == pytest.approx(change[1], rel=1e-12, abs=1e-15)


def test_a_log_without_a_ctd_keeps_one_density(tethys):
    nan = np.full(5, np.nan)
    np.testing.assert_array_equal(density_volume(tethys, nan, nan, np.linspace(0, 50, 5)), np.zeros(5))


def test_a_ctd_temperature_in_kelvin_is_one_line_naming_the_file(tmp_path):
    path = tmp_path / "201309121415_201309121425.nc4"
    ctd_log(path, np.random.default_rng(3), temperature_unit="K")
    with pytest.raises(ArchiveError, match=r"unknown unit 'K' for CTD_NeilBrown/sea_water_temperature") as info:
        build_tables(read_log(path))
    assert str(path) in str(info.value) and "\n" not in str(info.value)
