"""Wind environments shared by the model tests."""

import jax

import jaxaero as ja


def rough_air(key: int = 0, num_modes: int = 32, advection_n=(0.0, 0.0, 0.0)):
    """Shear in all three components + a downburst + a travelling gust + frozen turbulence."""
    return (
        ja.wind.LinearShear(wind_at_reference=(3.0, -4.0, 0.5), gradient=(0.01, 0.02, -0.002))
        + ja.wind.Downburst(center_ne=(600.0, 200.0), max_outflow=15.0, radius=600.0)
        + ja.wind.TravellingGust(
            amplitude=(2.0, 6.0, -4.0), direction=(1.0, 0.3, 0.0), length=150.0, speed=8.0,
            start=300.0,
        )
        + ja.wind.FrozenTurbulence(
            jax.random.PRNGKey(key), sigma=2.0, length_scale=300.0, num_modes=num_modes,
            kappa_range=(0.05, 20.0), advection_n=advection_n,
        )
    )  # fmt: skip
