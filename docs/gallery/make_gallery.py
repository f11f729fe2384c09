"""Figures of the validation gallery (docs/gallery/index.md), from the package's own scenes and references.

    python docs/gallery/make_gallery.py [OUTDIR] [--quick] [--only NAME ...]

Writes ``shock_tube.png``, ``sedov.png``, ``gyration_drift.png``,
``rebound_kepler.png``, ``disk_equilibrium.png``, ``viscous_ring.png``,
``jet_formation.png`` and ``collimated_jet.png`` (default: next to this
script), each a few tens of kB.
Every number in a figure comes from a run made here, compared with an exact or
independent solution of :mod:`diskjet.validation`.  ``--quick`` runs every
figure at a much lower resolution (a check that the script works, as in
``tests/test_gallery.py``; the figures are then noisier).

The default resolutions take a few minutes on two cores.
"""
import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import astropy.constants as const
import astropy.units as u
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import diskjet  # noqa: E402
from diskjet.core.render import column_density  # noqa: E402
from diskjet.io.snapshots import read_snapshot  # noqa: E402
from diskjet.scenes.viscous_ring import ring_viscosity  # noqa: E402
from diskjet.validation import riemann, sedov  # noqa: E402
from diskjet.validation import viscous_ring as ring  # noqa: E402
from diskjet.validation.rebound import compare_with_rebound  # noqa: E402

HERE = Path(__file__).resolve().parent
DPI = 80
plt.rcParams.update({"font.size": 8, "axes.titlesize": 9, "figure.dpi": DPI, "savefig.dpi": DPI})


def _save(fig, path):
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def shock_tube(outdir, quick):
    """Sod shock tube at t = 0.2 s: density, velocity and pressure of every particle against the exact solution."""
    n_x = 32 if quick else 64
    scene = diskjet.load_scene("shock_tube", overrides=[f"n_x={n_x}"])
    sim = scene.build()
    sim.evolve(scene.t_end)
    p = sim.particles
    x = p.position[:, 0].to_value(u.cm)
    sph = (p.density.to_value(u.g / u.cm ** 3), p.velocity[:, 0].to_value(u.cm / u.s), p.pressure.to_value(u.Ba))
    grid = np.linspace(-0.5, 0.5, 801)
    exact = riemann.exact_riemann(grid, sim.time.to_value(u.s), 1.0, 0.0, 1.0, 0.125, 0.0, 0.1, 1.4)
    inside = np.abs(x) < 0.5
    fig, axes = plt.subplots(1, 3, figsize=(9.6, 2.9), constrained_layout=True)
    labels = (r"$\rho$ [g cm$^{-3}$]", r"$v_x$ [cm s$^{-1}$]", "P [Ba]")
    for ax, values, ref, label in zip(axes, sph, exact, labels):
        error = np.mean(np.abs(values[inside] - np.interp(x[inside], grid, ref)))
        ax.plot(x[inside], values[inside], ".", ms=1.0, color="tab:blue", alpha=0.4, label="SPH particles")
        ax.plot(grid, ref, "k-", lw=0.9, label="exact (Riemann)")
        ax.set(xlabel="x [cm]", ylabel=label, xlim=(-0.5, 0.5))
        ax.set_title(f"mean |error| {error:.3f}")
    axes[0].legend(loc="lower left", fontsize=7, markerscale=6)
    fig.suptitle(f"Sod shock tube, {sim.n} particles (n_x = {n_x}), t = {sim.time.to_value(u.s):.2f} s", fontsize=9)
    return _save(fig, outdir / "shock_tube.png")


def _blast_profile(sim, edges):
    r = np.linalg.norm(sim.particles.position.to_value(u.cm), axis=1)
    rho = sim.particles.density.to_value(u.g / u.cm ** 3)
    index = np.digitize(r, edges) - 1
    n = len(edges) - 1
    counts = np.bincount(index, minlength=n + 1)[:n]
    return np.bincount(index, rho, minlength=n + 1)[:n] / np.maximum(counts, 1)


def sedov_blast(outdir, quick):
    """Sedov-Taylor blast: the density profile against the similarity solution, and the shock radius R(t)."""
    n_side = 12 if quick else 32
    scene = diskjet.load_scene("sedov", overrides=[f"n_side={n_side}"])
    sim = scene.build()
    edges = np.linspace(0.0, 0.5, 41)
    centres = 0.5 * (edges[1:] + edges[:-1])
    fine_edges = np.linspace(0.0, 0.5, 126)   # 0.004 cm shells: the peak's position to ~1% of R at t >= 0.01 s
    fine_centres = 0.5 * (fine_edges[1:] + fine_edges[:-1])
    gamma = 5.0 / 3.0
    start = np.empty(sim.n)   # each particle's distance from the centre before the blast, by id
    start[sim.state["ids"]] = np.linalg.norm(sim.state["position"], axis=1)
    times, radii, moved = [], [], []
    for t in np.linspace(0.01, 0.05, 5):
        sim.evolve(t * u.s)
        times.append(sim.time.to_value(u.s))
        radii.append(fine_centres[np.argmax(_blast_profile(sim, fine_edges))])   # a smoothing length behind the shock
        r = np.linalg.norm(sim.particles.position.to_value(u.cm), axis=1)
        displacement = float(np.sum(sim.particles.mass.to_value(u.g) * (r - start[sim.state["ids"]])))
        moved.append(sedov.displacement_radius(displacement, 1.0, gamma))
    profile = _blast_profile(sim, edges)
    fine = np.linspace(0.0, 0.5, 500)
    rho_exact = sedov.sedov_profile(fine, times[-1], 1.0, 1.0, gamma)[0]
    fig, (left, right) = plt.subplots(1, 2, figsize=(8.4, 3.0), constrained_layout=True)
    left.plot(centres, profile, "o", ms=3, color="tab:blue", label="SPH, shell averages")
    left.plot(fine, rho_exact, "k-", lw=0.9, label="Sedov-Taylor")
    left.set(xlabel="r [cm]", ylabel=r"$\rho$ [g cm$^{-3}$]", title=f"t = {times[-1]:.2f} s, {sim.n} particles")
    left.legend(fontsize=7)
    t_fine = np.linspace(0.005, 0.052, 100)
    right.plot(t_fine, [sedov.sedov_radius(1.0, 1.0, t, gamma) for t in t_fine], "k-", lw=0.9,
               label=r"$R = 1.152\,(E t^2/\rho)^{1/5}$")
    right.plot(times, moved, "o", color="tab:blue", ms=4, label="SPH, from the displaced mass")
    right.plot(times, radii, "x", color="tab:orange", ms=4, label="SPH density peak")
    worst = max(abs(r / sedov.sedov_radius(1.0, 1.0, t, gamma) - 1) for t, r in zip(times, moved))
    right.set(xlabel="t [s]", ylabel="shock radius [cm]",
              title=f"largest error of the displacement radius {100 * worst:.1f}%")
    right.legend(fontsize=7)
    fig.suptitle("Sedov-Taylor blast, E = 1 erg in gas of 1 g cm$^{-3}$, $\\gamma$ = 5/3", fontsize=9)
    return _save(fig, outdir / "sedov.png")


def gyration_and_drift(outdir, quick):
    """Gyration in a uniform field (Larmor circle) and the vertical drift of sub-Keplerian gas in a toroidal field."""
    units = diskjet.UnitSystem(length=u.AU, mass=u.M_sun)
    L, V, B, QM, T = (units.unit(k) for k in ("length", "velocity", "magnetic_field", "charge_to_mass", "time"))
    # (a) q/m = 1 code unit in B = 10 code units: omega_c = 10 per code time, v = 1: r_L = 0.1
    particles = diskjet.Particles(position=[[0.1, 0.0, 0.0]] * L, velocity=[[0.0, -1.0, 0.05]] * V,
                                  mass=1e-10 * units.unit("mass"), charge_to_mass=[1.0] * QM, units=units)
    field = diskjet.UniformField(B=[0.0, 0.0, 10.0] * B)
    sim = diskjet.Simulation(particles, units=units, field=field)
    track = []
    sim.evolve(3 * 2 * math.pi / 10 * T, callback=lambda s: track.append(s.particles.position.to_value(u.AU)[0]))
    track = np.array(track)
    speed_error = abs(float(np.linalg.norm(sim.particles.velocity[0].value)) / math.sqrt(1 + 0.05 ** 2) - 1)
    # (b) a fixed 1 solMass sink, B_phi = B0 (R0/R) tanh(z/z0) with q B0 < 0 and |omega_c| = 20 Omega_K at R0;
    # particles at R = 1 au, z = +-0.2 au at 0.8 and 1.0 times the circular speed
    z0 = np.array([0.2, -0.2, 0.2, -0.2])
    ratio = np.array([0.8, 0.8, 1.0, 1.0])
    r = np.sqrt(1 + z0 ** 2)
    v_phi = ratio * np.sqrt(1 / r ** 3)
    phi = np.arange(4) * 1.2   # distinct azimuths
    r_hat = np.c_[np.cos(phi), np.sin(phi), np.zeros(4)]
    phi_hat = np.c_[-np.sin(phi), np.cos(phi), np.zeros(4)]
    pos = r_hat + z0[:, None] * np.array([0.0, 0.0, 1.0])
    vel = v_phi[:, None] * phi_hat
    toroidal = diskjet.ToroidalField(B0=-1 * B, reference_radius=1 * u.AU, scale_height=0.05 * u.AU)
    qm = 20.0  # code units: omega_c = 20 at R0 where |B| = 1 code unit, Omega_K = 1
    particles = diskjet.Particles(position=pos * L, velocity=vel * V, mass=1e-10 * units.unit("mass"),
                                  charge_to_mass=np.full(4, qm) * QM, units=units)
    star = diskjet.CentralMass(sinks=[diskjet.Sink(mass=1 * u.M_sun, fixed=True)])
    sim = diskjet.Simulation(particles, units=units, field=toroidal, central_mass=star)
    times, heights = [], []
    t_end = (0.25 if quick else 1.0) * 2 * math.pi

    def record(s):
        times.append(s.time_code)
        heights.append(s.particles.position.to_value(u.AU)[:, 2].copy())

    record(sim)
    sim.evolve(t_end * T, callback=record)
    times, heights = np.array(times), np.array(heights)
    # guiding-centre theory at the start: v_d = F x omega_c / |omega_c|^2 with F = gravity + centrifugal
    w = qm * toroidal.evaluate(pos * u.AU, units=units).to_value(B)
    force = (v_phi ** 2 - 1 / r ** 3)[:, None] * r_hat - (z0 / r ** 3)[:, None] * np.array([0.0, 0.0, 1.0])
    v_drift = np.cross(force, w) / np.sum(w * w, axis=1)[:, None]

    fig, (left, right) = plt.subplots(1, 2, figsize=(8.4, 3.2), constrained_layout=True)
    phase = np.linspace(0, 2 * np.pi, 200)
    left.plot(0.1 * np.cos(phase), 0.1 * np.sin(phase), "k-", lw=0.8, label=r"$r_L = v_\perp / \omega_c$")
    left.plot(track[:, 0], track[:, 1], ".", ms=2, color="tab:blue", label="3 gyrations, 10 steps/rad")
    left.set(aspect="equal", xlabel="x [au]", ylabel="y [au]",
             title="uniform field: relative change of |v| " + ("0 (to the bit)" if speed_error == 0
                                                              else f"{speed_error:.1e}"))
    left.legend(fontsize=7, loc="upper right")
    years = times * T.to(u.yr)
    for k, (color, style) in enumerate([("tab:red", "-"), ("tab:red", "--"), ("0.4", "-"), ("0.4", "--")]):
        label = f"{ratio[k]:.1f} $v_c$, z$_0$ = {z0[k]:+.1f} au"
        right.plot(years, heights[:, k] - z0[k], style, color=color, lw=1.2, label=label)
        if ratio[k] < 1:
            right.plot(years, v_drift[k, 2] * times, ":", color="k", lw=1.0)
    right.set(xlabel="t [yr]", ylabel="z - z$_0$ [au]",
              title=r"toroidal field, $q B_0 < 0$: sub-Keplerian gas leaves the plane")
    right.plot([], [], ":", color="k", label="drift theory at t = 0")
    right.legend(fontsize=6.5, loc="center left")
    return _save(fig, outdir / "gyration_drift.png")


def rebound_kepler(outdir, quick):
    """Kepler orbit (e = 0.5) against REBOUND's IAS15 at three step sizes: position and energy differences."""
    orbits = 5 if quick else 20
    fig, (left, right) = plt.subplots(1, 2, figsize=(8.4, 3.0), constrained_layout=True)
    final = {}
    for steps, color in ((256, "tab:orange"), (512, "tab:green"), (1024, "tab:blue")):
        scene = diskjet.load_scene("kepler", overrides=["eccentricity=0.5"])
        sim = scene.build()
        period = 2 * math.pi / math.sqrt(1.0 + 1e-3) * sim.units.unit("time")
        ds = compare_with_rebound(sim, orbits * period, n_outputs=4 * orbits, dt=period / steps)
        t = ds.time.values
        dx = ds.position_difference.max("body").values
        final[steps] = dx[-1]
        left.loglog(t[1:], dx[1:], color=color, label=f"{steps} steps/orbit")
        right.semilogy(t[1:], np.abs(ds.energy_error_diskjet.values[1:]), color=color)
    right.semilogy(t[1:], np.maximum(np.abs(ds.energy_error_rebound.values[1:]), 1e-17), "k:", lw=0.8,
                   label="IAS15 itself")
    length = ds.position_difference.attrs["units"]
    left.set(xlabel=f"t [{ds.time.attrs['units']}]", ylabel=f"max |x - x_REBOUND| [{length}]",
             title=f"phase error / 4 per halving of dt ({final[256] / final[512]:.2f}, {final[512] / final[1024]:.2f})")
    left.legend(fontsize=7)
    right.set(xlabel=f"t [{ds.time.attrs['units']}]", ylabel="|E - E0| / |E0|", title="energy error: bounded, no drift")
    right.legend(fontsize=7)
    fig.suptitle(f"Kepler orbit, e = 0.5, a = 1 au, {orbits} orbits against REBOUND (IAS15)", fontsize=9)
    return _save(fig, outdir / "rebound_kepler.png")


def _rotation_profile(snap, edges, star_mass):
    pos = snap["position"].to(u.AU)
    vel = snap["velocity"].to(u.km / u.s)
    R = np.hypot(pos[:, 0], pos[:, 1])
    v_phi = (pos[:, 0] * vel[:, 1] - pos[:, 1] * vel[:, 0]) / R
    ratio = (v_phi / np.sqrt(const.G * star_mass / R)).decompose().value
    index = np.digitize(R.value, edges) - 1
    return np.array([np.median(ratio[index == k]) if np.any(index == k) else np.nan for k in range(len(edges) - 1)])


def disk_equilibrium(outdir, quick, workdir):
    """The disk without field and infall: surface density and rotation stay put over two inner orbits."""
    n = 800 if quick else 6000
    t_end = 0.5 if quick else 2.0
    scene = diskjet.make_scene("accretion_disk", n_particles=n, infall_fraction=0.0, field_strength=0 * u.G,
                               t_end=t_end * u.yr, run={"n_snapshots": 2})
    outrun = workdir / "disk_equilibrium"
    diskjet.run_scene(scene, outrun, overwrite=True, progress=False)
    ds = diskjet.open_run(outrun)
    sigma = ds.diskjet.quantity("surface_density").to(u.g / u.cm ** 2)
    radius = ds.radius.values
    fig, (left, right) = plt.subplots(1, 2, figsize=(8.4, 3.0), constrained_layout=True)
    for k, style in ((0, "k-"), (-1, "o")):
        left.semilogy(radius, sigma[k].value, style, ms=3, label=f"t = {float(ds.time[k]):.1f} yr")
    left.set(xlabel="R [au]", ylabel=r"$\Sigma$ [g cm$^{-2}$]", ylim=(sigma.value[sigma.value > 0].min(), None),
             title=r"surface density ($\Sigma \propto R^{-1}$, tapered edges)")
    left.legend(fontsize=7)
    edges = np.linspace(0.8, 4.2, 18)
    centres = 0.5 * (edges[1:] + edges[:-1])
    star = scene.parameters["star_mass"]
    for k, style in ((0, "k-"), (-1, "o")):
        right.plot(centres, _rotation_profile(read_snapshot(outrun / "snapshots.nc", k), edges, star), style, ms=3,
                   label=f"t = {float(ds.time[k]):.1f} yr")
    right.axhline(1.0, color="0.6", lw=0.8)
    right.set(xlabel="R [au]", ylabel=r"median $v_\phi / v_K$", title="rotation: pressure-supported, steady")
    right.legend(fontsize=7)
    drift = float(np.abs(ds.mass_disk[-1] / ds.mass_disk[0] - 1))
    fig.suptitle(f"Disk equilibrium: {n} particles, H/R = 0.08, alpha_SS = 0.01, no field "
                 f"(disk mass changed by {100 * drift:.2f}%)", fontsize=9)
    return _save(fig, outdir / "disk_equilibrium.png")


def viscous_ring_figure(outdir, quick, workdir):
    """The spreading ring (Lynden-Bell & Pringle 1974) against the analytic surface density."""
    n = 1000 if quick else 8000
    t_end = "0.2 yr" if quick else "0.5 yr"
    scene = diskjet.load_scene("viscous_ring", overrides=[f"n_particles={n}", f'run.t_end="{t_end}"',
                                                          "run.n_snapshots=1"])
    outrun = workdir / "viscous_ring"
    diskjet.run_scene(scene, outrun, overwrite=True, progress=False)
    units = scene.units
    edges = np.linspace(0.3, 1.7, 29)
    centres = 0.5 * (edges[1:] + edges[:-1])
    ring_mass = scene.parameters["ring_mass"].to_value(u.solMass)
    nu = ring_viscosity(scene.parameters, units)
    fig, ax = plt.subplots(figsize=(5.2, 3.2), constrained_layout=True)
    fine = np.linspace(0.2, 1.8, 400)
    for index, color in ((0, "0.5"), (-1, "tab:blue")):
        snap = read_snapshot(outrun / "snapshots.nc", index)
        time = units.to_code(snap["time"], "time", "time")
        tau = scene.parameters["initial_tau"] + ring.dimensionless_time(time, nu)
        pos = snap["position"].to_value(u.AU)
        annulus, _ = np.histogram(np.hypot(pos[:, 0], pos[:, 1]), edges, weights=snap["mass"].to_value(u.solMass))
        sph = annulus / (np.pi * np.diff(edges ** 2))
        error, _ = ring.l1_error(edges, annulus, tau, ring_mass)
        ax.plot(centres, sph, "o", ms=3, color=color, label=f"SPH, t = {snap['time'].to_value(u.yr):.1f} yr "
                f"(L1 {error:.3f})")
        ax.plot(fine, ring.surface_density(fine, tau, ring_mass), "-", color=color, lw=0.9,
                label=rf"analytic, $\tau$ = {tau:.3f}")
    ax.set(xlabel="R [au]", ylabel=r"$\Sigma$ [M$_\odot$ au$^{-2}$]",
           title=rf"viscous ring, {n} particles, $\nu = \alpha_{{SS}} c_s H$ ($\alpha_{{SS}}$ = 0.1)")
    ax.legend(fontsize=7)
    return _save(fig, outdir / "viscous_ring.png")


def jet_formation(outdir, quick, workdir):
    """The bipolar jet: edge-on column density, and jet mass against time with the field flipped or off."""
    n = 1000 if quick else 4000
    t_end = 1.0 if quick else 3.0
    cases = (("$q B_0 < 0$ (default)", dict(field_strength=-1 * u.mG), "tab:red"),
             ("field flipped", dict(field_strength=1 * u.mG), "tab:blue"),
             ("no field", dict(field_strength=0 * u.G), "0.4"))
    fig, (left, right) = plt.subplots(1, 2, figsize=(9.2, 3.4), constrained_layout=True,
                                      gridspec_kw={"width_ratios": [1.25, 1]})
    for k, (label, parameters, color) in enumerate(cases):
        scene = diskjet.make_scene("accretion_disk", n_particles=n, t_end=t_end * u.yr,
                                   run={"n_snapshots": 2, "diagnostics_per_snapshot": 10}, **parameters)
        outrun = workdir / f"jet_{k}"
        diskjet.run_scene(scene, outrun, overwrite=True, progress=False)
        ds = diskjet.open_run(outrun)
        total = float(ds.mass_total[0])
        right.plot(ds.time, 100 * ds.mass_jet_north / total, "-", color=color, label=f"{label}: north")
        right.plot(ds.time, 100 * ds.mass_jet_south / total, "--", color=color, label="south")
        if k == 0:
            snap = read_snapshot(outrun / "snapshots.nc", -1)
            pos = snap["position"].to_value(u.AU)
            h = snap["smoothing_length"].to_value(u.AU)
            image, extent = column_density(pos, snap["mass"].to_value(u.g), h, axes=(0, 2),
                                           extent=(-8, 8, -6, 6), n_pixels=220)   # g / au^2
            sigma = image / u.AU.to(u.cm) ** 2
            top = sigma.max()
            shown = left.imshow(np.log10(np.maximum(sigma, top * 1e-4)), origin="lower", extent=extent,
                                cmap="magma", aspect="equal", interpolation="nearest")
            fig.colorbar(shown, ax=left, label=r"log$_{10}$ column density [g cm$^{-2}$]", shrink=0.9)
            jet_height = scene.parameters["jet_height"].to_value(u.AU)
            for z in (jet_height, -jet_height):
                left.axhline(z, color="cyan", lw=0.6, ls=":")
            left.set(xlabel="x [au]", ylabel="z [au]", title=f"edge-on at t = {snap['time'].to_value(u.yr):.1f} yr "
                     f"(dotted: |z| = jet height)")
    right.set(xlabel="t [yr]", ylabel="jet mass [% of the gas]", title=f"{n} particles, magnetisation 2")
    right.legend(fontsize=6.5, ncol=1, loc="upper left")
    return _save(fig, outdir / "jet_formation.png")


def collimated_jet(outdir, quick, workdir):
    """The collimated jet of a rotating hourglass field: edge-on column density, opening angle and speed."""
    n = 1000 if quick else 4000
    t_end = 1.5 if quick else 6.0
    rotating = dict(field_strength=1 * u.mG, poloidal_field_strength=0.5 * u.mG)
    cases = (("toroidal field alone (default)", dict(), "0.4"),
             ("rotating hourglass + toroidal, $q B_0 > 0$", rotating, "tab:red"),
             ("rotating hourglass + toroidal, $q B_0 < 0$", dict(rotating, field_strength=-1 * u.mG), "tab:blue"))
    fig, (left, middle, right) = plt.subplots(1, 3, figsize=(11, 3.6), constrained_layout=True,
                                              gridspec_kw={"width_ratios": [0.9, 1, 1]})
    for k, (label, parameters, color) in enumerate(cases):
        scene = diskjet.make_scene("accretion_disk", n_particles=n, t_end=t_end * u.yr,
                                   run={"n_snapshots": 2, "diagnostics_per_snapshot": 12}, **parameters)
        outrun = workdir / f"collimated_{k}"
        diskjet.run_scene(scene, outrun, overwrite=True, progress=False)
        ds = diskjet.open_run(outrun)
        middle.plot(ds.time, ds.jet_mean_angle, "-", color=color, label=label)
        right.plot(ds.time, ds.jet_speed_mean, "-", color=color)
        if k == 1:
            snap = read_snapshot(outrun / "snapshots.nc", -1)
            pos = snap["position"].to_value(u.AU)
            h = snap["smoothing_length"].to_value(u.AU)
            image, extent = column_density(pos, snap["mass"].to_value(u.g), h, axes=(0, 2),
                                           extent=(-12, 12, -19, 19), n_pixels=200)   # g / au^2
            sigma = image / u.AU.to(u.cm) ** 2
            top = sigma.max()
            shown = left.imshow(np.log10(np.maximum(sigma, top * 1e-4)), origin="lower", extent=extent,
                                cmap="magma", aspect="equal", interpolation="nearest")
            fig.colorbar(shown, ax=left, label=r"log$_{10}$ column density [g cm$^{-2}$]", shrink=0.9)
            left.set(xlabel="x [au]", ylabel="z [au]",
                     title=f"edge-on at t = {snap['time'].to_value(u.yr):.1f} yr, rotating field")
    v_inner = np.sqrt(const.G * const.M_sun / u.AU).to_value(u.km / u.s)
    right.axhline(v_inner, color="k", lw=0.6, ls=":")
    right.text(0.1, v_inner + 1, "orbital speed at the inner edge", fontsize=6.5)
    middle.set(xlabel="t [yr]", ylabel="jet opening angle [deg]",
               title=f"{n} particles: mass-weighted angle from the axis")
    middle.legend(fontsize=6.5, loc="lower left")
    right.set(xlabel="t [yr]", ylabel="mean jet speed [km/s]", title="the rotating field does work")
    return _save(fig, outdir / "collimated_jet.png")


FIGURES = {
    "shock_tube": shock_tube,
    "sedov": sedov_blast,
    "gyration_drift": gyration_and_drift,
    "rebound_kepler": rebound_kepler,
    "disk_equilibrium": disk_equilibrium,
    "viscous_ring": viscous_ring_figure,
    "jet_formation": jet_formation,
    "collimated_jet": collimated_jet,
}
NEEDS_WORKDIR = {"disk_equilibrium", "viscous_ring", "jet_formation", "collimated_jet"}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("outdir", nargs="?", default=str(HERE), help="where the PNGs go (default: docs/gallery)")
    parser.add_argument("--quick", action="store_true", help="low resolution: a check that everything runs")
    parser.add_argument("--only", nargs="+", choices=sorted(FIGURES), help="make only these figures")
    args = parser.parse_args(argv)
    outdir = Path(args.outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="diskjet-gallery-") as tmp:
        for name in args.only or FIGURES:
            start = time.perf_counter()
            extra = (Path(tmp),) if name in NEEDS_WORKDIR else ()
            path = FIGURES[name](outdir, args.quick, *extra)
            print(f"{path}: {path.stat().st_size / 1024:.0f} kB, {time.perf_counter() - start:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
