"""Outputs of system identification: the actuator YAML and a Markdown report with plots."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

from jimi_description.params import PHI_NAMES, HypoSeaParams
from jimi_estimator.sysid import EQUATIONS, SysIdResult

_UNITS = {
    'R_m': 'ohm',
    'L_m': 'H',
    'K_T': 'N m/A',
    'I_r': 'kg m^2',
    'I_j': 'kg m^2',
    'b_r': 'N m s/rad',
    'b_e': 'N m s/rad',
    'b_j': 'N m s/rad',
    'K_e': 'N/m',
    'l_p': 'm',
}


def actuator_yaml(
    results: dict[str, tuple[HypoSeaParams, SysIdResult]],
    source: str,
    write_unseparated: bool = False,
) -> str:
    """The `actuators:` section of a jimi_description robot YAML with identified values.

    A parameter the record does not separate keeps its prior value (its comment says why),
    unless `write_unseparated`.
    """
    lines = [
        f'# HypoSEA parameters identified by `jimi sysid` from {source}.',
        '# Same format as jimi_description/config/*.yaml (actuators section); identified values',
        '# carry "+- std" comments; the rest are copied from the prior description.',
        'actuators:',
    ]
    for name, (base, res) in results.items():
        p = res.params(base, write_unseparated)
        lines.append(f'  {name}:')
        for f in fields(p):
            value = getattr(p, f.name)
            if isinstance(value, str):
                text = value
            elif isinstance(value, int):
                text = str(value)
            else:
                text = repr(float(value))
            comment = ''
            why = res.unseparated.get(f.name)
            if f.name in PHI_NAMES and why and not write_unseparated:
                comment = (
                    f'  # [{_UNITS[f.name]}] prior kept: this record does not separate it '
                    f'({why}; it gave {res.estimates[f.name]:.4g})'
                )
            elif f.name in PHI_NAMES:
                comment = (
                    f'  # [{_UNITS[f.name]}] identified, +- {res.std[f.name]:.3g}'
                    f' (prior {res.prior[f.name]:.6g})'
                    + (f'; NOT SEPARATED by this record: {why}' if why else '')
                )
            lines.append(f'    {f.name}: {text}{comment}')
    return '\n'.join(lines) + '\n'


def write_report(
    path: Path,
    results: dict[str, tuple[HypoSeaParams, SysIdResult]],
    source: str,
    balance: dict[str, dict[str, float]] | None = None,
) -> list[Path]:
    """Markdown report (estimates, std devs, residual RMS, power balance) + PNG residual plots."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    images: list[Path] = []
    out = [f'# System identification report: {source}', '']
    for name, (_base, res) in results.items():
        out += [
            f'## {name}',
            '',
            f'{res.samples} samples received, {res.lost} lost '
            f'({100.0 * res.lost / max(res.samples + res.lost, 1):.1f} %).',
            '',
            '| parameter | estimate | std dev | prior | change | separated by this record? |',
            '|---|---|---|---|---|---|',
        ]
        for k in PHI_NAMES:
            est, sd, pr = res.estimates[k], res.std[k], res.prior[k]
            change = 100.0 * (est - pr) / pr if pr else float('nan')
            why = res.unseparated.get(k)
            verdict = f'**no**: {why}' if why else 'yes'
            out.append(
                f'| {k} [{_UNITS[k]}] | {est:.5g} | {sd:.2g} | {pr:.5g} | {change:+.1f} % '
                f'| {verdict} |'
            )
        if res.unseparated:
            out += [
                '',
                'A parameter is not separated when its term weighs under 5 % of its equation',
                '(the record lacks its excitation), its std dev is over 2.5 % of the estimate,',
                'it moves over 2 % when the smoothing cut-off goes to 2/3 or 1.5 x, or its',
                'estimate correlates over 0.95 with another (jimi_estimator/sysid.py). The YAML',
                'keeps the prior for those unless `--write-unseparated`.',
            ]
        out += ['', '| equation | residual RMS | relative to its largest term |', '|---|---|---|']
        units = {'electrical': 'V', 'rotor': 'N m', 'joint': 'N m'}
        for e in EQUATIONS:
            rel = 100.0 * res.relative_residual.get(e, float('nan'))
            out.append(f'| {e} | {res.residual_rms[e]:.4g} {units[e]} | {rel:.1f} % |')
        for e in res.poor_fits():
            out.append(f'\n**Warning**: the {e} equation is poorly explained (> 10 %).')
        if balance and name in balance:
            b = balance[name]
            out += [
                '',
                'Power balance over the bag with the identified parameters (EKF):',
                f'mean electrical {b["electrical"]:.3f} W, '
                f'mean unmodelled {b["unmodelled"]:.3f} W '
                f'({100.0 * b["unmodelled"] / b["electrical"]:+.2f} %).',
                '',
                'The same over the RTS-smoothed states (offline; far less sensitive to the',
                'tau_ext random-walk tuning, see docs/ESTIMATION.md): mean electrical '
                f'{b["rts_electrical"]:.3f} W, mean unmodelled {b["rts_unmodelled"]:.3f} W '
                f'({100.0 * b["rts_unmodelled"] / b["rts_electrical"]:+.2f} %).',
            ]
        fig, axes = plt.subplots(len(EQUATIONS), 2, figsize=(10, 7))
        for row, e in enumerate(EQUATIONS):
            r = res.residuals[e]
            axes[row, 0].plot(res.t - res.t[0], r, lw=0.4)
            axes[row, 0].set_ylabel(f'{e} [{units[e]}]')
            axes[row, 1].hist(r, bins=80)
        axes[-1, 0].set_xlabel('t [s]')
        axes[0, 0].set_title('residuals (low-passed equations)')
        axes[0, 1].set_title('histogram')
        fig.tight_layout()
        image = path.with_name(f'{path.stem}_{name}_residuals.png')
        fig.savefig(image, dpi=90)
        plt.close(fig)
        images.append(image)
        out += ['', f'![residuals of {name}]({image.name})', '']

    path.write_text('\n'.join(out) + '\n')
    return images
