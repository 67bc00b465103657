"""Figures and Markdown reports of an identification (thesis Figs. 3.4-3.6, 3.10-3.12).

Each ``plot_*`` function writes one PNG with matplotlib's Agg backend (no display
needed) and returns its path; :func:`write_markdown` assembles them into a report.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = [
    "plot_bode",
    "plot_data",
    "plot_family_steps",
    "plot_relative_error",
    "plot_residuals",
    "plot_uncertain_steps",
    "plot_validation",
    "plot_validation_input",
    "write_markdown",
]


def _fig(rows: int = 1):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.6 * rows + 0.6), sharex=True, squeeze=False)
    return fig, axes[:, 0]


def _save(fig, path) -> Path:
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_data(t, raw, processed, path, labels=("input", "output")) -> Path:
    """Plot the initial and processed identification data (Fig. 3.4).

    Parameters
    ----------
    t : array_like
        Times [s].
    raw, processed : tuple of array_like
        ``(u, y)`` before and after preprocessing.
    path : str or Path
        PNG to write.
    labels : tuple of str, optional
        Axis labels of input and output (with units).

    Returns
    -------
    Path
        The PNG.
    """
    fig, ax = _fig(2)
    for i in range(2):
        ax[i].plot(t, raw[i], lw=0.8, label="recorded")
        ax[i].plot(t, processed[i], lw=0.8, label="processed")
        ax[i].set_ylabel(labels[i])
        ax[i].grid(True, alpha=0.3)
    ax[0].legend(loc="upper right")
    ax[-1].set_xlabel("t [s]")
    ax[0].set_title("Initial and processed identification data (cf. Fig. 3.4)")
    return _save(fig, path)


def plot_validation(t, y, y_hat, start: int, path, fit_percent: float | None = None, label="output") -> Path:
    """Model output against the measured output on the validation half (Fig. 3.5).

    Parameters
    ----------
    t, y, y_hat : array_like
        Times [s], measured and simulated output over the record.
    start : int
        First validation sample.
    path : str or Path
        PNG to write.
    fit_percent : float, optional
        Shown in the legend.
    label : str, optional
        Output axis label.

    Returns
    -------
    Path
        The PNG.
    """
    fig, ax = _fig(1)
    t = np.asarray(t)
    ax[0].plot(t[start:], np.asarray(y)[start:], lw=0.8, label="measured")
    fit = f" (fit {fit_percent:.1f} %)" if fit_percent is not None else ""
    ax[0].plot(t[start:], np.asarray(y_hat)[start:], lw=0.8, label="identified model" + fit)
    ax[0].set_ylabel(label)
    ax[0].set_xlabel("t [s]")
    ax[0].grid(True, alpha=0.3)
    ax[0].legend(loc="upper right")
    ax[0].set_title("Identified model and validation data (cf. Fig. 3.5)")
    return _save(fig, path)


def plot_validation_input(t, u, start: int, path, label="input") -> Path:
    """Input on the validation half (Fig. 3.6).

    Parameters
    ----------
    t, u : array_like
        Times [s] and input over the record.
    start : int
        First validation sample.
    path : str or Path
        PNG to write.
    label : str, optional
        Axis label.

    Returns
    -------
    Path
        The PNG.
    """
    fig, ax = _fig(1)
    ax[0].step(np.asarray(t)[start:], np.asarray(u)[start:], where="post", lw=0.8)
    ax[0].set_ylabel(label)
    ax[0].set_xlabel("t [s]")
    ax[0].grid(True, alpha=0.3)
    ax[0].set_title("Model validation input signal (cf. Fig. 3.6)")
    return _save(fig, path)


def plot_residuals(test, dt: float, path) -> Path:
    """Residual autocorrelation (3.53) and residual-input cross-correlation (3.52) with 99 % bands.

    Parameters
    ----------
    test : ResidualTest
        From :func:`~lambda_model.identification.validation.residual_tests`.
    dt : float
        Sample period [s] (lags are shown in seconds).
    path : str or Path
        PNG to write.

    Returns
    -------
    Path
        The PNG.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(8, 5.8))
    ax[0].stem(test.lags[1:] * dt, test.r_e[1:], basefmt=" ")
    ax[0].axhspan(-test.bound_e, test.bound_e, color="C1", alpha=0.2, label="99 % band")
    ax[0].set_title(
        f"residual autocorrelation: {'white' if test.white else 'NOT white'} "
        f"(Q = {test.q_e:.1f}, 99 % limit {test.limit_e:.1f})"
    )
    ax[1].stem(test.cross_lags * dt, test.r_eu, basefmt=" ")
    ax[1].axhspan(-test.bound_eu, test.bound_eu, color="C1", alpha=0.2, label="99 % band")
    ax[1].set_title(
        f"residual-input cross-correlation: {'independent' if test.independent else 'NOT independent'} "
        f"(Q = {test.q_eu:.1f}, limit {test.limit_eu:.1f})"
    )
    ax[1].set_xlabel("lag [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right")
    return _save(fig, path)


def plot_bode(systems, labels, path, omega=None) -> Path:
    """Magnitude and phase of one or more models.

    Parameters
    ----------
    systems : sequence of control.TransferFunction
        Models.
    labels : sequence of str
        Legend entries.
    path : str or Path
        PNG to write.
    omega : array_like, optional
        Frequencies [rad/s].

    Returns
    -------
    Path
        The PNG.
    """
    omega = np.logspace(-2, 2, 400) if omega is None else np.asarray(omega)
    fig, ax = _fig(2)
    for g, lab in zip(systems, labels, strict=True):
        h = g(1j * omega)
        ax[0].semilogx(omega, 20 * np.log10(np.abs(h)), label=lab)
        ax[1].semilogx(omega, np.degrees(np.unwrap(np.angle(h))), label=lab)
    ax[0].set_ylabel("magnitude [dB]")
    ax[1].set_ylabel("phase [deg]")
    ax[1].set_xlabel("omega [rad/s]")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend()
    return _save(fig, path)


def plot_family_steps(model, t, path) -> Path:
    """Step responses of the identified acceleration models (Fig. 3.10).

    Parameters
    ----------
    model : AccelerationModel
        Family and nominal.
    t : array_like
        Times [s].
    path : str or Path
        PNG to write.

    Returns
    -------
    Path
        The PNG.
    """
    import control

    fig, ax = _fig(1)
    for k, (g, dm) in enumerate(zip(model.family, model.step_Nm, strict=True)):
        y = control.step_response(g.tf(), t).outputs.reshape(-1)
        nominal = k == model.nominal_index
        ax[0].plot(
            t, y, lw=2.0 if nominal else 1.0, label=f"step {dm:.0f} N*m" + (" (nominal)" if nominal else "")
        )
    ax[0].set_ylabel("dN_e/dt per N*m [rad/s^2/(N*m)]")
    ax[0].set_xlabel("t [s]")
    ax[0].grid(True, alpha=0.3)
    ax[0].legend()
    ax[0].set_title("Step responses of identified transfer functions (cf. Fig. 3.10)")
    return _save(fig, path)


def plot_relative_error(model, path) -> Path:
    """Relative errors of the members and the weight bound (Fig. 3.11).

    Parameters
    ----------
    model : AccelerationModel
        Family, nominal and weight.
    path : str or Path
        PNG to write.

    Returns
    -------
    Path
        The PNG.
    """
    fig, ax = _fig(1)
    w = model.omega
    for k, row in enumerate(model.rel_errors):
        if k != model.nominal_index:
            ax[0].loglog(w, row, lw=1.0, label=f"|G_{k}/G_nom - 1|")
    order = len(model.weight.poles())
    ax[0].loglog(w, np.abs(model.weight(1j * w)), "k--", lw=2.0, label=f"|W| (order {order})")
    ax[0].set_xlabel("omega [rad/s]")
    ax[0].grid(True, which="both", alpha=0.3)
    ax[0].legend()
    ax[0].set_title("Relative error and weight bound (cf. Fig. 3.11)")
    return _save(fig, path)


def plot_uncertain_steps(model, t, path, n_samples: int = 11) -> Path:
    """Step responses of the family and of the uncertain model (Fig. 3.12).

    Parameters
    ----------
    model : AccelerationModel
        Family, nominal and weight.
    t : array_like
        Times [s].
    path : str or Path
        PNG to write.
    n_samples : int, optional
        Number of real perturbations ``delta`` in [-1, 1].

    Returns
    -------
    Path
        The PNG.
    """
    import control

    from .acceleration import uncertain_step_responses

    fig, ax = _fig(1)
    env = uncertain_step_responses(model, t, deltas=np.linspace(-1, 1, n_samples))
    for k, row in enumerate(env):
        ax[0].plot(t, row, color="0.7", lw=0.8, label="G_nom (1 + W delta)" if k == 0 else None)
    for g, dm in zip(model.family, model.step_Nm, strict=True):
        ax[0].plot(
            t, control.step_response(g.tf(), t).outputs.reshape(-1), lw=1.2, label=f"identified, {dm:.0f} N*m"
        )
    ax[0].set_xlabel("t [s]")
    ax[0].grid(True, alpha=0.3)
    ax[0].legend()
    ax[0].set_title("Identified and uncertain step responses (cf. Fig. 3.12)")
    return _save(fig, path)


def write_markdown(path, title: str, sections) -> Path:
    """Write a Markdown report.

    Parameters
    ----------
    path : str or Path
        Report file; images are linked relative to its directory.
    title : str
        Report title.
    sections : sequence of (str, str, list of Path)
        Heading, Markdown text and images of each section.

    Returns
    -------
    Path
        The report.
    """
    path = Path(path)
    lines = [f"# {title}", ""]
    for heading, text, images in sections:
        lines += [f"## {heading}", "", text.strip(), ""]
        for img in images:
            rel = (
                Path(img).resolve().relative_to(path.parent.resolve())
                if Path(img).is_absolute()
                else Path(img)
            )
            lines += [f"![{Path(img).stem}]({rel.as_posix()})", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
    return path
