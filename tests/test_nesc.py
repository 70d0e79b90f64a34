"""NASA TM-2015-218675 atmospheric check cases 7 and 8 (DESIGN.md §8 rung 8).

The dropped sphere (1 slug, 0.5 ft diameter, C_D = 0.1) from 30 000 ft over (0°, 0°) at
rest relative to the Earth, WGS-84 rotating Earth with J2, US76 atmosphere. Case 7: steady
20 ft/s wind from the west; case 8: east wind linear in altitude, −20 ft/s at 0 ft to
+70 ft/s at 30 000 ft. The six reference simulations spread by about 1 ft; the equations
of DESIGN.md reproduce the closest (sim_04) to better than 0.001 ft, so anything beyond
0.05 ft / 0.005 ft/s would be a modelling difference, not noise (the issue's bounds).

The reference CSVs live in ``../shared/nesc`` beside the checkout; without them (a fresh
clone) the test checks the published values at t = 30 s from that folder's README.
"""

import csv

import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

FT = 0.3048
SLUG = 14.5939029  # kg
CASES = {
    7: "Atmos_07_DroppedSphereSteadyWind",
    8: "Atmos_08_DroppedSphere2DWindShear",
}
# Published values at t = 30 s for sim_04 (../shared/nesc/README.md): altitude (ft), east and
# down Earth-relative velocity (ft/s; None where not listed).
PUBLISHED_SIM04 = {7: (16285.1612, 4.708376, 863.966977), 8: (16290.9979, 8.731000, None)}


def shear_east(r, t, p):
    altitude_ft = -r[2] / FT
    east = (-20.0 + 90.0 * altitude_ft / 30000.0) * FT
    return jnp.stack([jnp.zeros_like(east), east, jnp.zeros_like(east)])


WINDS = {
    7: ja.wind.Constant(velocity_n=(0.0, 20.0 * FT, 0.0)),
    8: ja.wind.Function(shear_east),
}


@pytest.fixture(scope="module")
def flights():
    sphere = ja.aircraft.Sphere(mass=SLUG, reference_area=0.1963495 * FT**2, drag_coefficient=0.1)
    model = ja.PointMassQuaternion(sphere, earth=ja.WGS84(), atmosphere=ja.US76())
    out = {}
    for case, wind in WINDS.items():
        y0 = model.initial_state(
            latitude=0.0, longitude=0.0, altitude=30000.0 * FT, velocity_o=jnp.zeros(3), wind=wind
        )
        out[case] = ja.simulate(
            model, y0, t1=30.0, wind=wind, ts=jnp.linspace(0.0, 30.0, 301), rtol=1e-12, atol=1e-12
        )
    return out


def load(shared_dir, case, sim):
    path = shared_dir / "nesc" / CASES[case] / f"Atmos_0{case}_sim_0{sim}.csv"
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0] if rows[0][k] != ""}


@pytest.mark.slow
@pytest.mark.parametrize("case", [7, 8])
def test_nesc_against_closest_reference(flights, shared_dir, case):
    tr = flights[case]
    altitude_ft = np.asarray(tr.altitude) / FT
    v_ft = np.asarray(tr.velocity_o) / FT
    if shared_dir is None or not (shared_dir / "nesc").is_dir():
        alt, east, down = PUBLISHED_SIM04[case]
        assert abs(altitude_ft[-1] - alt) <= 0.05
        assert abs(v_ft[-1, 1] - east) <= 0.005
        if down is not None:
            assert abs(v_ft[-1, 2] - down) <= 0.005
        return
    errors = {}
    for sim in (1, 2, 3, 4, 6):
        ref = load(shared_dir, case, sim)
        n = min(len(ref["time"]), len(altitude_ft))
        np.testing.assert_allclose(ref["time"][:n], np.asarray(tr.ts[:n]), atol=1e-9)
        errors[sim] = (
            np.max(np.abs(altitude_ft[:n] - ref["altitudeMsl_ft"][:n])),
            np.max(
                np.abs(v_ft[:n] - np.stack([ref[f"feVelocity_ft_s_{c}"][:n] for c in "XYZ"], 1))
            ),
            ref,
        )
    closest = min(errors, key=lambda s: errors[s][0])
    alt_err, vel_err, ref = errors[closest]
    assert alt_err <= 0.05, (
        f"altitude off the closest NESC simulation (sim_0{closest}) by {alt_err} ft"
    )
    assert vel_err <= 0.005, f"velocity off sim_0{closest} by {vel_err} ft/s"
    # Airspeed: |V_K − V_W| against the reference's true airspeed where it is given.
    if "trueAirspeed_nmi_h" in ref:
        tas_ft = ref["trueAirspeed_nmi_h"] * 6076.11549 / 3600.0
        np.testing.assert_allclose(np.asarray(tr.airspeed) / FT, tas_ft, atol=0.005)
    else:
        wind_ft = np.asarray(tr.wind_o) / FT
        tas = np.linalg.norm(v_ft - wind_ft, axis=1)
        np.testing.assert_allclose(np.asarray(tr.airspeed) / FT, tas, rtol=1e-10)
    # The published endpoint as well, so a change of the CSVs cannot hide a regression.
    alt, east, _ = PUBLISHED_SIM04[case]
    assert abs(altitude_ft[-1] - alt) <= 0.05 and abs(v_ft[-1, 1] - east) <= 0.005
