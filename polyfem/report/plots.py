"""Log-log convergence plots (matplotlib, Agg backend)."""

from __future__ import annotations

import math

from polyfem.results import ERROR_KEYS, probe_columns, value_label


def convergence_plot(result, path, title: str | None = None):
    """Errors against h on log-log axes, with the observed rate of the finest pair in the legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hs = [lv.h for lv in result.levels]
    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=110)
    for key in ERROR_KEYS:
        es = [lv.errors.get(key) for lv in result.levels]
        if any(e is None or not math.isfinite(e) or e <= 0 for e in es):
            continue
        r = result.rates(key)[-1]
        ax.loglog(hs, es, "o-", label=f"{key} (rate {r:.2f})" if r is not None else key)
    # reference slopes anchored at the coarsest level
    if len(hs) > 1:
        e0 = next(iter(result.levels[0].errors.values()), 1.0)
        for order, style in ((1, ":"), (2, "--")):
            ax.loglog(hs, [e0 * (h / hs[0]) ** order for h in hs], "k" + style, lw=0.8, label=f"O(h^{order})")
    ax.set_xlabel("h (mean edge length)")
    ax.set_ylabel("error")
    ax.invert_xaxis()
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(title or result.name)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def probe_plot(result, path, title: str | None = None):
    """Probe values against h (log h axis, finest on the right), one line per probe and
    component: how a point value such as a tip deflection converges under refinement."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hs = [lv.h for lv in result.levels]
    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=110)
    columns = [probe_columns(lv.probes) for lv in result.levels]
    scale = max((abs(v) for cols in columns for v in cols.values()), default=0.0)
    for col in columns[0]:
        vals = [cols[col] for cols in columns]
        if scale > 0 and max(abs(v) for v in vals) <= 1e-12 * scale:
            continue  # a component that stays zero
        ax.semilogx(hs, vals, "o-", label=col)
    ax.set_xlabel("h (mean edge length)")
    ax.set_ylabel("probe value")
    ax.invert_xaxis()
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(title or f"{result.name}: probes")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def sweep_plot(sweep, path, column: str):
    """``column`` (a probe or its ratio) at the finest level of every combination, against
    the first numeric swept key, one line per value of the other keys."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xkey = next((k for k in sweep.keys if all(isinstance(r.values[k], (int, float)) for r in sweep.runs)), None)
    fig, ax = plt.subplots(figsize=(6.5, 4.5), dpi=110)
    lines: dict = {}
    rows = sweep.rows()
    for run in sweep.runs:
        if run.result is None or not run.result.levels:
            continue
        mine = [r for r in rows if all(r.get(k) == value_label(v) for k, v in run.values.items())]
        last = mine[-1] if mine else {}
        if last.get(column) is None:
            continue
        # the values only (the keys are the legend's title)
        other = ", ".join(value_label(v) for k, v in run.values.items() if k != xkey) or sweep.name
        x = run.values[xkey] if xkey else len(lines.get(other, []))
        lines.setdefault(other, []).append((x, last[column]))
    # Poisson's ratio near 1/2 (a locking study): log of 1/2 − ν, incompressible to the right
    # (ν = 1/2 itself, with the mixed formulation, at 0 of a linear stretch about 0)
    near_half = bool(xkey) and xkey.rsplit(".", 1)[-1].startswith("nu") and all(
        0 <= x <= 0.5 for pts in lines.values() for x, _ in pts)
    gaps = [0.5 - x for pts in lines.values() for x, _ in pts if x < 0.5]
    for other, pts in lines.items():
        pts.sort()
        xs = [0.5 - p[0] for p in pts] if near_half else [p[0] for p in pts]
        ax.plot(xs, [p[1] for p in pts], "o-", label=other)
    if near_half and gaps:
        if len(gaps) < sum(len(p) for p in lines.values()):
            ax.set_xscale("symlog", linthresh=min(gaps), linscale=0.5)
            ticks = sorted(set(gaps)) + [0.0]
            ax.set_xticks(ticks, [f"{t:g}" for t in ticks[:-1]] + ["0"])
        else:
            ax.set_xscale("log")
        ax.invert_xaxis()
    values = [y for pts in lines.values() for _, y in pts]
    if column.endswith("_ratio") and values:  # a ratio to its reference: 1 and a margin in view
        ax.set_ylim(min(min(values), 0.98) - 0.01, max(max(values), 1.02) + 0.01)
    ax.set_xlabel(f"1/2 − {xkey}" if near_half else (xkey or "combination"))
    ax.set_ylabel(column)
    ax.grid(True, alpha=0.3)
    ax.set_title(f"{sweep.name}: {column} (finest level)")
    title = ", ".join(k for k in sweep.keys if k != xkey) or None
    if len(lines) > 4:  # many lines: the legend beside the axes, where it hides none of them
        fig.set_size_inches(9.0, 4.5)
        ax.legend(fontsize=7, title=title, title_fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    else:
        ax.legend(fontsize=7, title=title, title_fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
