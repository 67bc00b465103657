"""The λ_ref(T_ice, N_e) map of thesis Sec. 6.3, from the plant's own equilibria.

The thesis addresses a two-dimensional map with the optimal engine torque T_ice^opt and the
engine speed and reads the steady-state λ there; the controller rejects the transient deviation
from it. This module tabulates that steady-state in-cylinder λ from the equilibria of
:class:`lambda_model.plant.HybridPlant` (all derivatives zero, EM command 0 V), so a closed loop
that reaches λ = λ_ref in steady state needs no steady EM torque. Grid points without a
gas-path equilibrium are filled by linear interpolation (or end-value extension) along the
torque axis of their speed and listed in the file.

Run ``python -m lambda_model.reference_map -o FILE`` to write the map in the YAML layout of
``lambda_mu_controller.reference_map`` (``T_ice_Nm``, ``N_e_rad_s``, ``lambda_ref``).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

__all__ = ["DEFAULT_TORQUES_NM", "DEFAULT_SPEEDS_RPM", "equilibrium_lambda_map", "write_map", "main"]

RPM = 2.0 * math.pi / 60.0  # rad/s per rpm

#: Torque axis [N·m]: the experiments' loads (100-600 N·m) densely, up to 1200 N·m coarsely.
DEFAULT_TORQUES_NM = (
    50.0,
    100.0,
    150.0,
    200.0,
    250.0,
    300.0,
    350.0,
    400.0,
    450.0,
    500.0,
    550.0,
    600.0,
    700.0,
    800.0,
    1000.0,
    1200.0,
)
#: Speed axis [rpm]: the propeller-law range of Table 5.3 and the experiments' 1500/1600 rpm.
DEFAULT_SPEEDS_RPM = (1000.0, 1100.0, 1300.0, 1500.0, 1600.0, 1700.0, 1900.0)


def equilibrium_lambda_map(params, torques_nm=DEFAULT_TORQUES_NM, speeds_rpm=DEFAULT_SPEEDS_RPM):
    """Tabulate the equilibrium in-cylinder λ over (T_ice, N_e).

    Parameters
    ----------
    params : lambda_model.parameters.Parameters
        Plant parameter set.
    torques_nm : sequence of float
        Increasing engine-torque axis [N·m] (brake torque with the EM at 0 V).
    speeds_rpm : sequence of float
        Increasing engine-speed axis [rpm].

    Returns
    -------
    lam : numpy.ndarray
        λ_ref, shape ``(len(torques_nm), len(speeds_rpm))``.
    filled : list of (float, float)
        ``(T [N·m], N_e [rpm])`` points without an equilibrium, filled along the torque axis.
    """
    from lambda_model.plant import HybridPlant

    plant = HybridPlant(params, noise=False)
    T = np.asarray(torques_nm, float)
    N = np.asarray(speeds_rpm, float)
    if np.any(np.diff(T) <= 0) or np.any(np.diff(N) <= 0):
        raise ValueError("torque and speed axes must be strictly increasing")
    lam = np.full((T.size, N.size), np.nan)
    for j, n in enumerate(N):
        for i, m in enumerate(T):
            try:
                lam[i, j] = float(plant.steady_state(float(n), float(m))["lambda_cyl"])
            except Exception:  # no gas-path equilibrium (e.g. compressor outside its map)
                pass
    filled = []
    for j in range(N.size):
        ok = np.isfinite(lam[:, j])
        if not ok.any():
            raise RuntimeError(f"no equilibrium at any torque at {N[j]:.0f} rpm")
        for i in np.flatnonzero(~ok):
            filled.append((float(T[i]), float(N[j])))
        lam[~ok, j] = np.interp(T[~ok], T[ok], lam[ok, j])
    return lam, filled


def write_map(
    path: Path | str,
    params,
    parameter_file: str = "",
    torques_nm=DEFAULT_TORQUES_NM,
    speeds_rpm=DEFAULT_SPEEDS_RPM,
) -> Path:
    """Write the map as YAML for ``reference.source: map`` of the controller node.

    Parameters
    ----------
    path : path-like
        Output file.
    params : lambda_model.parameters.Parameters
        Plant parameter set.
    parameter_file : str
        Name of the parameter file (recorded with the parameter set's value hash,
        :func:`lambda_model.parameters.parameter_set_sha256`).
    torques_nm, speeds_rpm : sequence of float
        Axes (see :func:`equilibrium_lambda_map`).

    Returns
    -------
    Path
    """
    from lambda_model.parameters import parameter_set_sha256

    lam, filled = equilibrium_lambda_map(params, torques_nm, speeds_rpm)
    lines = [
        "# lambda_ref(T_ice, N_e) map (thesis Sec. 6.3): equilibrium in-cylinder lambda of the plant",
        "# (lambda_model.plant.HybridPlant.steady_state, EM at 0 V), written by",
        "#   python -m lambda_model.reference_map",
        f"# parameter file: {Path(parameter_file).name or 'default'}  "
        f"parameter set sha256: {parameter_set_sha256(params)}",
        "# Rows: T_ice_Nm [N*m] (the torque demand without an optimiser); columns: N_e_rad_s [rad/s]",
        f"# ({', '.join(f'{n:.0f}' for n in speeds_rpm)} rpm). Bilinear, clamped at the edges.",
        f"# Filled along the torque axis (no equilibrium): {filled if filled else 'none'}",
        "T_ice_Nm: [" + ", ".join(f"{t:.1f}" for t in torques_nm) + "]",
        "N_e_rad_s: [" + ", ".join(f"{n * RPM:.6f}" for n in speeds_rpm) + "]",
        "lambda_ref:",
    ]
    lines += ["- [" + ", ".join(f"{v:.5f}" for v in row) + "]" for row in lam]
    out = Path(path)
    out.write_text("\n".join(lines) + "\n")
    return out


def main(argv=None) -> int:
    """Command line: ``python -m lambda_model.reference_map -o FILE [--parameters YAML]``."""
    from lambda_model.parameters import default_parameter_file, load_parameters

    ap = argparse.ArgumentParser(
        prog="python -m lambda_model.reference_map", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("-o", "--output", required=True, help="map YAML to write")
    ap.add_argument("--parameters", default=None, help="plant parameter file (default: CAT 3176B)")
    args = ap.parse_args(argv)
    pfile = args.parameters or str(default_parameter_file())
    out = write_map(args.output, load_parameters(pfile), pfile)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
