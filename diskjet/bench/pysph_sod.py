"""PySPH on diskjet's 3D Sod tube: a script run by an interpreter that has PySPH (``pip install pysph``).

Usage (what :func:`diskjet.bench.shock.run_pysph` runs)::

    python pysph_sod.py initial.npz final.npz --output-dir DIR --threads 2

``initial.npz`` holds the particles of diskjet's ``shock_tube`` scene in cgs
(positions, velocities, masses, internal energies, smoothing lengths), the
periodic box and ``gamma``, ``t_end``.  The run uses PySPH's compressible
scheme of Price (2012) (``GasDScheme``, "mpm": adaptive h from the density
summation, artificial viscosity with the Morris-Monaghan switch and
artificial conductivity, predictor-corrector integrator, adaptive time step)
with the cubic spline kernel and ``h = 1.2 x spacing``, the settings of
PySPH's own Sod example, in the same periodic box with OpenMP.

``final.npz`` gets the end state (x, density, x velocity, pressure) and a JSON
``info`` string: the wall time of the integration (``seconds``), of PySPH's
code generation and compilation (``compile_seconds``), the number of steps,
the scheme and the PySPH version.  The script needs numpy and PySPH only
(not diskjet), and imports PySPH only when run.
"""
import argparse
import json
import sys
import time

import numpy as np


def run(initial, final, output_dir, threads):
    """Run PySPH on the particles of ``initial`` and write the end state to ``final``.

    Parameters
    ----------
    initial, final : str
        Paths of the input and output ``.npz`` files (cgs units).
    output_dir : str
        Folder for PySPH's own files.
    threads : int
        OpenMP threads.
    """
    import pysph
    from pysph.base.kernels import CubicSpline
    from pysph.base.nnps import DomainManager
    from pysph.base.utils import get_particle_array as gpa
    from pysph.solver.application import Application
    from pysph.sph.scheme import GasDScheme

    data = np.load(initial)
    gamma = float(data["gamma"])
    t_end = float(data["t_end"])
    lower, upper = data["lower"], data["upper"]
    pos, vel = data["position"], data["velocity"]
    mass, energy = data["mass"], data["internal_energy"]
    # PySPH's h is the kernel's scale: its cubic spline has support 2 h, like diskjet's
    h = data["smoothing_length"]

    class Sod3D(Application):
        def create_domain(self):
            return DomainManager(xmin=lower[0], xmax=upper[0], ymin=lower[1], ymax=upper[1], zmin=lower[2],
                                 zmax=upper[2], periodic_in_x=True, periodic_in_y=True, periodic_in_z=True)

        def create_particles(self):
            rho = np.ones_like(mass)  # the first density summation sets it
            fluid = gpa(name="fluid", x=pos[:, 0], y=pos[:, 1], z=pos[:, 2], u=vel[:, 0], v=vel[:, 1],
                        w=vel[:, 2], m=mass, e=energy, h=h, rho=rho, p=(gamma - 1.0) * rho * energy, h0=h.copy())
            self.scheme.setup_properties([fluid])
            return [fluid]

        def create_scheme(self):
            return GasDScheme(fluids=["fluid"], solids=[], dim=3, gamma=gamma, kernel_factor=1.2, alpha1=1.0,
                              alpha2=0.1, beta=2.0, update_alpha1=True, update_alpha2=True, has_ghosts=True)

        def configure_scheme(self):
            self.scheme.configure_solver(kernel=CubicSpline(dim=3), dt=1e-4, tf=t_end, adaptive_timestep=True,
                                         cfl=0.3, pfreq=10 ** 9)

    app = Sod3D(fname="sod3d", output_dir=output_dir)
    started = time.perf_counter()
    app.setup(["--openmp", "--disable-output", "-q", "-d", output_dir])
    compile_seconds = time.perf_counter() - started
    started = time.perf_counter()
    app.solver.solve(False)
    seconds = time.perf_counter() - started
    fluid = app.particles[0]
    n = fluid.get_number_of_particles()
    info = {"seconds": seconds, "compile_seconds": compile_seconds, "steps": int(app.solver.count),
            "scheme": "GasDScheme mpm", "version": pysph.__version__, "threads": threads}
    np.savez(final, x=fluid.x[:n].copy(), density=fluid.rho[:n].copy(), velocity_x=fluid.u[:n].copy(),
             pressure=fluid.p[:n].copy(), info=json.dumps(info))


def main(argv=None):
    """Command line of the script; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("initial")
    parser.add_argument("final")
    parser.add_argument("--output-dir", required=True)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    run(args.initial, args.final, args.output_dir, args.threads)
    return 0


if __name__ == "__main__":
    sys.exit(main())
