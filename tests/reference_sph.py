"""Slow, obvious O(N^2) SPH sums: the oracle for the compiled passes."""
import numpy as np

from diskjet.core.kernels import kernel_table


def pair_geometry(pos, period):
    d = pos[:, None, :] - pos[None, :, :]
    for k in range(3):
        if period[k] > 0:
            d[..., k] -= period[k] * np.round(d[..., k] / period[k])
    r = np.sqrt((d ** 2).sum(axis=-1))
    return d, r


def density(pos, mass, h, kernel, period):
    """rho_i, Omega_i and (sum m dW/dh) at given h (no iteration)."""
    d, r = pair_geometry(pos, period)
    q = r / h[:, None]
    f, df = kernel_table(kernel, q.ravel())
    f = f.reshape(q.shape)
    df = df.reshape(q.shape)
    w = f / h[:, None] ** 3
    dwdh = -(3 * f + q * df) / h[:, None] ** 4
    rho = (mass[None, :] * w).sum(axis=1)
    omega = 1 + h / (3 * rho) * (mass[None, :] * dwdh).sum(axis=1)
    return rho, omega


def pressure_acceleration(pos, mass, h, rho, omega, pressure, kernel, period):
    """Conservative grad-h pressure acceleration, no viscosity."""
    d, r = pair_geometry(pos, period)
    with np.errstate(invalid="ignore", divide="ignore"):
        e = np.where(r[..., None] > 0, d / r[..., None], 0.0)
    def dwdr(hh):
        q = r / hh
        _, df = kernel_table(kernel, q.ravel())
        return df.reshape(q.shape) / hh ** 4
    fi = dwdr(h[:, None])
    fj = dwdr(h[None, :])
    pt = pressure / (omega * rho ** 2)
    coef = -mass[None, :] * (pt[:, None] * fi + pt[None, :] * fj)
    return (coef[..., None] * e).sum(axis=1)
