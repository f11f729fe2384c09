"""diskjet: 3D SPH accretion disks and pseudo-MHD jets.

Physical inputs are astropy Quantities, converted once into code units with
G = 1 by a :class:`UnitSystem`; the numerical core is Numba on plain float64
arrays; outputs come back as Quantities and netCDF files for xarray.
"""
from ._version import __version__

from .units import UnitError, UnitSystem
from .particles import Particles
from .physics.hydro import (Adiabatic, ArtificialConductivity, ArtificialViscosity, Hydro, Isothermal,
                            LocallyIsothermal, Polytropic)
from .physics.boundary import OpenBoundary, PeriodicBox
from .errors import SimulationError
from .simulation import Simulation
from .timestepping import TimeStepping

__all__ = [
    "UnitSystem", "UnitError", "Particles", "Simulation", "SimulationError", "TimeStepping",
    "Hydro", "Isothermal", "LocallyIsothermal", "Adiabatic", "Polytropic", "ArtificialViscosity",
    "ArtificialConductivity", "PeriodicBox", "OpenBoundary", "__version__",
]

from .physics.fields import (CustomField, DipoleField, FieldSum, HelicalField, HourglassField,  # noqa: E402
                             Lorentz, MagneticField, RotatingField, SplitMonopoleField, ToroidalField, UniformField,
                             VerticalField, charge_to_mass_by_region, charge_to_mass_for_magnetisation)

__all__ += ["MagneticField", "UniformField", "ToroidalField", "VerticalField", "DipoleField",
            "SplitMonopoleField", "HelicalField", "HourglassField", "RotatingField", "FieldSum", "CustomField",
            "Lorentz", "charge_to_mass_for_magnetisation", "charge_to_mass_by_region"]

from .physics.gravity import CentralMass, SelfGravity, Sink  # noqa: E402
from .physics.cooling import BetaCooling  # noqa: E402
from .physics.ionisation import Ionisation  # noqa: E402
from .physics.supply import MassSupply  # noqa: E402

__all__ += ["Sink", "CentralMass", "SelfGravity", "BetaCooling", "MassSupply", "Ionisation"]

from .io.runs import open_run  # noqa: E402  (also registers the ``diskjet`` xarray accessors)
from .io.snapshots import open_snapshots  # noqa: E402
from .io.restart import from_checkpoint  # noqa: E402

__all__ += ["open_run", "open_snapshots", "from_checkpoint"]

from .io.views import to_yt  # noqa: E402  (yt itself is imported only when it is called)

__all__ += ["to_yt"]

from .sweep.combine import open_sweep  # noqa: E402  (Dask itself is imported only when a sweep runs)

__all__ += ["open_sweep"]

from .scenes import load_scene, make_scene  # noqa: E402
from .run import run_scene  # noqa: E402

__all__ += ["load_scene", "make_scene", "run_scene"]
