"""dray: energy use of battery-electric and diesel drayage trucks.

``dray.physics`` is the full simulator; ``dray.datasets``, ``dray.surrogate``
and ``dray.cli`` build on it (dependencies flow cli -> surrogate -> datasets
-> physics).
"""

__version__ = "0.1.0"

from dray.physics import (  # noqa: E402
    DrayError,
    Settings,
    Weather,
    make_vehicle,
    read_cycle,
    read_geojson,
    simulate,
    simulate_batch,
)


def predict(route, **kwargs):
    """Surrogate prediction of trip energy; see :func:`dray.surrogate.predict.predict`."""
    from dray.surrogate.predict import predict as _predict

    return _predict(route, **kwargs)


__all__ = ["DrayError", "Settings", "Weather", "__version__", "make_vehicle", "predict",
           "read_cycle", "read_geojson", "simulate", "simulate_batch"]
