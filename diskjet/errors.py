"""The error a Simulation raises when the integration cannot go on."""
import numpy as np


class SimulationError(RuntimeError):
    """The integration cannot go on (non-finite values, non-converged smoothing lengths, collapsed step ...).

    Attributes
    ----------
    ids : numpy.ndarray
        Stable ids of the particles concerned (may be empty).
    cause : str
        Short machine-readable cause: "non-finite", "negative-energy", "smoothing-length", "timestep-collapse",
        "minimum-image".
    """

    def __init__(self, message, ids=(), cause=""):
        super().__init__(message)
        self.ids = np.asarray(ids, dtype=np.int64)
        self.cause = cause
