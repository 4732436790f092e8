"""Outputs of system identification: the actuator YAML and a Markdown report with plots."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

from jimi_description.params import PHI_NAMES, HypoSeaParams, RobotParams
from jimi_estimator.robot_sysid import RobotSysIdResult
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


_LINK_UNITS = {'mass': 'kg', 'inertia': 'kg m^2'}


def links_yaml(
    result: RobotSysIdResult, prior: RobotParams, write_unseparated: bool = False
) -> str:
    """The `links:` section (jimi_description format) with the identified masses and inertias.

    The CoM distances a, b are the description's (the records cannot separate them from the
    masses); a value the records do not determine keeps the prior, unless `write_unseparated`.
    """
    fitted = result.link_params(prior, write_unseparated)
    lines = ['links:  # identified masses and inertias; a, b (CoM) from the prior description']
    for name, link in fitted.items():
        lines.append(f'  {name}:')
        for key in ('mass', 'inertia'):
            why = result.unseparated.get(f'{name}.{key}')
            unit = _LINK_UNITS[key]
            est, sd = result.links[name][key], result.link_std[name][key]
            prior_value = getattr(getattr(prior, name), key)
            if why and not write_unseparated:
                comment = (
                    f'[{unit}] prior kept: the records do not separate it ({why}; '
                    f'it gave {est:.4g})'
                )
            else:
                comment = f'[{unit}] identified, +- {sd:.3g} (prior {prior_value:.6g})'
                if why:
                    comment += f'; NOT SEPARATED by these records: {why}'
            lines.append(f'    {key}: {getattr(link, key)!r}  # {comment}')
        lines.append(f'    a: {link.a!r}  # [m]')
        lines.append(f'    b: {link.b!r}  # [m]')
    return '\n'.join(lines) + '\n'


def write_robot_report(
    path: Path, result: RobotSysIdResult, prior: RobotParams, source: str
) -> None:
    """Markdown report of a robot identification: estimates, checks, rows per phase."""
    path.parent.mkdir(parents=True, exist_ok=True)
    out = [f'# Robot identification report: {source}', '']
    phases = ', '.join(f'{k} {v:.1f} s' for k, v in result.phases.items())
    out += [f'Rigid-body rows from: {phases}.', '']
    for name, values in result.actuators.items():
        p = prior.actuators[name]
        out += [f'## {name}', '', '| parameter | estimate | std dev | prior | separated? |']
        out.append('|---|---|---|---|---|')
        for k, v in values.items():
            why = result.unseparated.get(f'{name}.{k}')
            out.append(
                f'| {k} [{_UNITS[k]}] | {v:.5g} | {result.actuator_std[name][k]:.2g} '
                f'| {getattr(p, k):.5g} | {f"**no**: {why}" if why else "yes"} |'
            )
        out.append('')
    out += ['## Links', '', '| link | parameter | estimate | std dev | prior | separated? |']
    out.append('|---|---|---|---|---|---|')
    for name, values in result.links.items():
        link = getattr(prior, name)
        for k, v in values.items():
            why = result.unseparated.get(f'{name}.{k}')
            out.append(
                f'| {name} | {k} [{_LINK_UNITS[k]}] | {v:.5g} | {result.link_std[name][k]:.2g} '
                f'| {getattr(link, k):.5g} | {f"**no**: {why}" if why else "yes"} |'
            )
    out += ['', '## Rows', '', '| rows | count | residual RMS / largest term |', '|---|---|---|']
    for g, n in result.rows.items():
        out.append(f'| {g} | {n} | {100.0 * result.relative_residual[g]:.1f} % |')
    path.write_text('\n'.join(out) + '\n')
