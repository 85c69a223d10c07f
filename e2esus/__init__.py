"""e2esus: exact frequency-domain mechanics of suspensions.

Elements (wires, point masses, driven points) are modules whose Laplace-domain
Green's functions map the forces at their attachment points to accelerations
there; equating accelerations at every joint gives ``T R = A X``.
"""

from .analysis.fit import FitResult, fit, read_measurements
from .assembly import Assembly, Joint, assemble
from .errors import BackendError, ChannelError, E2esusError, ModelError, ParameterError
from .model import Model
from .modelfile import load_model
from .pygwinc_params import from_pygwinc
from .response import FrequencyResponse

__all__ = [
    "Assembly", "Joint", "assemble", "Model", "load_model", "from_pygwinc", "FrequencyResponse",
    "E2esusError", "ModelError", "ParameterError", "ChannelError", "BackendError",
    "fit", "FitResult", "read_measurements", "study",
]

__version__ = "0.1.0"


def __getattr__(name):
    # the studies (Dask, Parquet) are imported when first asked for, not with every model
    if name == "study":
        from .studies import study

        return study
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
