"""``report.html``: one self-contained page (inline CSS, figures as base64 PNG ``data:`` URIs, no scripts).

Every value taken from the summary is rendered by :func:`ahv.report.formatting.cell_text` in an element
carrying ``data-path`` (its path in ``summary.json``), so the page and the JSON cannot disagree and a test
can prove it. Table rows carry ``data-id`` (the row id) where the summary has one.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ahv.report.choices import DOCS
from ahv.report.formatting import MARK_CLASSES, cell_text, path_text

__all__ = ["render_report"]

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 2em auto;
       max-width: 1200px; padding: 0 1em; color: #1a1a1a; line-height: 1.4; }
h1 { font-size: 1.6em; } h2 { border-bottom: 2px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: .8em 0 1.2em; font-size: .9em; }
th, td { border: 1px solid #ccc; padding: .25em .5em; vertical-align: top; }
th { background: #f0f0f0; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.pass { background: #d9f2d9; color: #0a5c0a; font-weight: 600; }
td.miss { background: #f9d6d5; color: #8a1410; font-weight: 600; }
td.notjudged { background: #eee; color: #555; }
td.info { color: #345; } td.notrun { background: #fff3cd; color: #6b4e00; }
.banner { padding: .6em 1em; border-radius: 4px; margin: 1em 0; font-weight: 600; }
.banner.ok { background: #d9f2d9; } .banner.bad { background: #fff3cd; }
img.figure { max-width: 100%; border: 1px solid #ddd; }
.note { color: #555; font-size: .9em; }
code { background: #f4f4f4; padding: 0 .2em; }
nav ul { columns: 2; }
"""


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _cell(parent: Mapping | Sequence, key: str | int, path: Sequence, cls: str = "num") -> str:
    """A ``<td>`` showing ``parent[key]`` with its ``data-path``."""
    return f'<td class="{cls}" data-path="{_e(path_text((*path, key)))}">{_e(cell_text(parent, key))}</td>'


def _text(value: Any) -> str:
    return f"<td>{_e(value)}</td>"


def _mark_cell(row: Mapping, path: Sequence) -> str:
    mark = str(row.get("mark", ""))
    return _cell(row, "mark", path, MARK_CLASSES.get(mark, "notjudged"))


def _doc_link(key: str) -> str:
    rel = DOCS.get(key, key)
    root = Path(__file__).resolve().parents[3]
    target = root / rel
    if target.is_file():
        return f'<a href="{_e(target.as_uri())}">{_e(rel)}</a>'
    return f"<code>{_e(rel)}</code>"


def _image(out_dir: Path, rel: str | None, alt: str) -> str:
    if not rel:
        return '<p class="note">figure not available</p>'
    path = out_dir / rel
    try:
        data = base64.b64encode(path.read_bytes()).decode("ascii")
    except OSError:
        return f'<p class="note">figure {_e(rel)} not available</p>'
    return f'<p><img class="figure" alt="{_e(alt)}" src="data:image/png;base64,{data}"></p>'


def _table(headers: Sequence[str], body: Sequence[str], cls: str = "") -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in headers)
    attr = f' class="{cls}"' if cls else ""
    return f"<table{attr}><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _judged_table(section: str | tuple, rows: list, labels: tuple[str, ...]) -> str:
    """Judged numbers: the ``labels`` columns, then paper, ahv, deviation, tolerance, mark and note."""
    base = (section,) if isinstance(section, str) else tuple(section)
    body = []
    for i, r in enumerate(rows):
        p = (*base, "rows", i)
        cells = [_text(r[k]) for k in labels]
        cells += [
            _cell(r, "paper", p),
            _cell(r, "ours", p),
            _cell(r, "deviation", p),
            _cell(r, "tolerance", p),
        ]
        body.append(_tr(r, [*cells, _mark_cell(r, p), _text(r.get("note", ""))]))
    return _table((*labels, "paper", "ahv", "deviation", "tolerance", "mark", "note"), body)


def _tr(row: Mapping | None, cells: Sequence[str]) -> str:
    attr = f' data-id="{_e(row["id"])}"' if row is not None and "id" in row else ""
    return f"<tr{attr}>{''.join(cells)}</tr>"


# --- sections -----------------------------------------------------------------------------------------------
def _header(s: Mapping) -> str:
    prov = s.get("provenance", {})
    tasks = s.get("tasks", [])
    unfinished = [t["name"] for t in tasks if t["status"] != "done"]
    if s.get("complete"):
        banner = '<div class="banner ok">Complete: every task ran.</div>'
    elif s.get("interrupted"):
        banner = (
            f'<div class="banner bad">Interrupted: unfinished tasks {_e(", ".join(unfinished))}. '
            "What was finished is shown.</div>"
        )
    else:
        banner = (
            f'<div class="banner bad">Incomplete: unfinished tasks {_e(", ".join(unfinished))} '
            "(see Provenance).</div>"
        )
    counts = s.get("counts", {})
    body = []
    for section in ("table1", "table2", "figures", "total"):
        c = counts.get(section)
        if c is None:
            continue
        cells = [
            _text(
                {"table1": "Table 1", "table2": "Table 2", "figures": "Figs. 2-4", "total": "total"}[section]
            )
        ]
        cells += [_cell(c, k, ("counts", section)) for k in ("pass", "miss", "not_judged")]
        body.append(_tr(None, cells))
    return (
        f"<h1>{_e(s.get('title', 'ahv reproduction'))}</h1>"
        f'<p>Mode: <b data-path="mode">{_e(s.get("mode"))}</b> · ahv {_e(prov.get("ahv_version", "?"))} · '
        f"git {_e(str(prov.get('git_revision', '?'))[:12])} · started {_e(s.get('started_utc'))}</p>"
        f"{banner}"
        "<p>Every number below comes from <code>summary.json</code> in this directory (paper value, ours, "
        "deviation, tolerance, mark). A <b>miss</b> is a published number or statement that this model does "
        "not reproduce within the tolerance; the misses are shown, not hidden.</p>"
        + _table(("section", "pass", "miss", "not judged"), body)
    )


def _nav() -> str:
    items = [
        ("table1", "Table 1: trim points"),
        ("table2", "Table 2: modal characteristics"),
        ("envelope", "Where the design point sits"),
        ("fig3", "Fig. 3: nominal SCFDM"),
        ("fig4", "Fig. 4: perturbations and disturbances"),
        ("fig2", "Fig. 2: alpha-loop laws"),
        ("matched", "Paper-matched plant (calibrated, not judged with the above)"),
        ("beyond", "Beyond the paper"),
        ("choices", "Modelling choices"),
        ("provenance", "Provenance"),
        ("files", "Files"),
    ]
    return "<nav><ul>" + "".join(f'<li><a href="#{k}">{_e(v)}</a></li>' for k, v in items) + "</ul></nav>"


def _not_run(what: str) -> str:
    return f'<p class="note">{_e(what)}: not run (see the task list under Provenance).</p>'


def _table1(
    s: Mapping, prefix: tuple = (), heading: str = '<h2 id="table1">Table 1: trim points</h2>'
) -> str:
    t1 = s.get("table1")
    out = [heading]
    if not t1:
        return "".join(out) + _not_run("Table 1")
    out.append(
        "<p>Steady level flight, forces from the first-principles kernel; "
        f"{_e(t1.get('note', ''))}. Tolerances: alpha ±0.2 deg, delta_e ±0.5 deg, Phi ±0.01, eta ±10 %. "
        "The paper lists <i>Ma 6.5, H 24 km</i> twice with different values (docs/model-notes.md "
        "§13.11); ours is shown beside both rows, neither is judged.</p>"
    )
    out.append(_judged_table((*prefix, "table1"), t1["rows"], ("condition", "model", "quantity")))
    body = []
    for i, r in enumerate(t1.get("trims", [])):
        p = (*prefix, "table1", "trims", i)
        body.append(
            _tr(
                r,
                [
                    _text(r["condition"]),
                    _text(r["model"]),
                    _cell(r, "residual", p),
                    _cell(r, "converged", p, ""),
                    _text(r.get("error", "")),
                ],
            )
        )
    out.append("<p>Trim solutions (scaled residual of the trim equations):</p>")
    out.append(_table(("condition", "model", "residual", "converged", "error"), body))
    return "".join(out)


def _checks_table(rows: Sequence[Mapping], base: Sequence) -> str:
    body = []
    for i, r in enumerate(rows):
        p = (*base, i)
        body.append(
            _tr(
                r,
                [
                    _text(r["check"]),
                    _text(r["paper"]),
                    _cell(r, "ours", p),
                    _text(r["criterion"]),
                    _mark_cell(r, p),
                    _text(r.get("note", "")),
                ],
            )
        )
    return _table(("check", "paper", "ahv", "criterion", "mark", "note"), body)


def _table2(
    s: Mapping,
    prefix: tuple = (),
    heading: str = '<h2 id="table2">Table 2: modal characteristics at Ma 8, H 26 km</h2>',
) -> str:
    t2 = s.get("table2")
    out = [heading]
    if not t2:
        return "".join(out) + _not_run("Table 2")
    out.append(
        "<p>Each model trimmed and linearised (central differences), eigenvalues labelled from their "
        "participation factors and matched to the paper's by label. Complex pairs: "
        f"{_e(t2.get('comparison', ''))}. Tolerance ±10 % (WCFDM ±3 %).</p>"
    )
    out.append(_judged_table((*prefix, "table2"), t2["rows"], ("model", "mode", "part")))
    out.append("<p>The paper's statements about Table 2:</p>")
    out.append(_checks_table(t2.get("statements", []), (*prefix, "table2", "statements")))
    for kind, modes in t2.get("modes", {}).items():
        body = []
        for i, m in enumerate(modes):
            p = (*prefix, "table2", "modes", kind, i)
            body.append(
                _tr(
                    None,
                    [
                        _text(m["label"]),
                        _cell(m, "real", p),
                        _cell(m, "imag", p),
                        _cell(m, "wn_rad_s", p),
                        _cell(m, "zeta", p),
                        _text(m.get("dominant_state", "")),
                    ],
                )
            )
        out.append(f"<p>All eigenvalues of the {_e(kind)} model (pairs by their Im &gt; 0 member):</p>")
        out.append(_table(("label", "Re [1/s]", "Im [rad/s]", "wn [rad/s]", "zeta", "dominant state"), body))
    return "".join(out)


def _envelope(s: Mapping, out_dir: Path) -> str:
    env = s.get("envelope")
    out = ['<h2 id="envelope">Where the design point sits: the flight envelope</h2>']
    if not env:
        return "".join(out) + _not_run("The flight envelope")
    p = ("envelope",)
    out.append(
        f"<p>Context, not a paper result: steady level flight of the {_e(env['model'])} model trimmed on the "
        f"{_e(env['force_source'])} forces over {_e(env['grid'])} "
        f'(<span data-path="envelope/n_trimmed">{_e(cell_text(env, "n_trimmed"))}</span> of '
        f'<span data-path="envelope/n_points">{_e(cell_text(env, "n_points"))}</span> points trim), '
        "coloured by why a point does not trim (<code>ahv envelope</code>, docs/dynamics.md); the stars are "
        "the paper's Table 1 conditions. Right: the thermal-choking margin Phi_choke - Phi of each trim.</p>"
    )
    out.append(_image(out_dir, env.get("png"), "flight envelope"))
    body = [_tr(None, [_text(k), _cell(env["reasons"], k, (*p, "reasons"))]) for k in env.get("reasons", {})]
    out.append(_table(("reason", "points"), body))
    body = []
    for i, r in enumerate(env.get("points", [])):
        q = (*p, "points", i)
        cells = [_text(r["condition"]), _cell(r, "trimmed", q, ""), _cell(r, "reason", q, "")]
        cells += [_cell(r, k, q) for k in ("phi", "phi_choke", "phi_margin", "ceiling_km")]
        body.append(_tr(r, [*cells, _cell(r, "above", q, "")]))
    headers = ("condition", "trims", "reason", "Phi", "Phi_choke", "margin", "highest trim [km]", "above it")
    out.append(_table(headers, body))
    return "".join(out)


def _scenario_block(s: Mapping, name: str, prefix: tuple = ()) -> str:
    sc = s.get("scenarios", {}).get(name)
    if not sc:
        return _not_run(f"scenario {name}")
    p = (*prefix, "scenarios", name)
    info = [
        _tr(None, [_text("description"), _text(sc["description"])]),
        _tr(None, [_text("calibration"), _text(sc.get("calibration", "none (first principles)"))]),
        _tr(None, [_text("model / force source"), _text(f"{sc['model']} / {sc['force_source']}")]),
        _tr(None, [_text("duration"), _cell(sc, "duration_s", p)]),
        _tr(None, [_text("time step"), _cell(sc, "dt_s", p)]),
        _tr(None, [_text("save rate"), _cell(sc, "save_rate_hz", p)]),
        _tr(None, [_text("status"), _cell(sc, "status", p, "")]),
        _tr(None, [_text("simulated"), _cell(sc, "simulated_s", p)]),
        _tr(None, [_text("wall time"), _cell(sc, "wall_time_s", p)]),
    ]
    if sc.get("message"):
        info.append(_tr(None, [_text("message"), _cell(sc, "message", p, "")]))
    if sc.get("envelope_note"):
        info.append(_tr(None, [_text("where it left the table"), _cell(sc, "envelope_note", p, "")]))
    files = " · ".join(f'<a href="{_e(f)}">{_e(f)}</a>' for f in sc.get("files", {}).values())
    info.append(_tr(None, [_text("time histories"), f"<td>{files}</td>"]))
    metrics = []
    for i, m in enumerate(sc.get("metrics", [])):
        metrics.append(_tr(m, [_text(m["metric"]), _text(m["unit"]), _cell(m, "value", (*p, "metrics", i))]))
    return (
        f"<h3>Scenario {_e(name)}</h3>"
        + _table(("item", "value"), info)
        + "<details open><summary>metrics (ahv.sim.metrics)</summary>"
        + _table(("metric", "unit", "value"), metrics)
        + "</details>"
    )


def _figure(
    s: Mapping, out_dir: Path, fig: str, title: str, intro: str, prefix: tuple = (), level: int = 2
) -> str:
    hid = "_".join((*prefix, fig))
    out = [f'<h{level} id="{_e(hid)}">{_e(title)}</h{level}>', f"<p>{_e(intro)}</p>"]
    f = s.get("figures", {}).get(fig)
    if not f:
        out.append(_not_run(title))
        names = ("fig2a", "fig2b", "fig2c") if fig == "fig2" else (fig,)
        out += [_scenario_block(s, n, prefix) for n in names if n in s.get("scenarios", {})]
        return "".join(out)
    out.append(_image(out_dir, f.get("png"), title))
    out.append(_checks_table(f.get("checks", []), (*prefix, "figures", fig, "checks")))
    out += [_scenario_block(s, n, prefix) for n in f.get("scenarios", [])]
    return "".join(out)


def _matched(s: Mapping, out_dir: Path) -> str:
    """The paper-matched plant: its factors and their plausibility, its counts, Tables 1-2 and Figs. 3-4."""
    m = s.get("matched")
    out = ['<h2 id="matched">Paper-matched plant (calibrated; not part of the verdict above)</h2>']
    if not m:
        return "".join(out) + '<p class="note">Not run (no calibration given).</p>'
    p0 = ("matched",)
    out.append(
        f'<div class="banner bad" data-path="matched/label">{_e(m.get("label", ""))}</div>'
        f"<p>{_e(m.get('note', ''))}. It serves a user who wants the paper's controller on a plant that "
        "behaves like the paper's; the first-principles model above is <code>ahv</code>'s result. Factors "
        "outside their plausible range and broken physical limits are flagged, not hidden.</p>"
    )
    body = []
    for i, f in enumerate(m.get("factors", [])):
        p = (*p0, "factors", i)
        cells = [_text(f["factor"]), _cell(f, "value", p), _cell(f, "default", p)]
        flag = "" if f["plausible"] else "miss"
        cells += [_cell(f, "plausible_low", p), _cell(f, "plausible_high", p), _cell(f, "plausible", p, flag)]
        body.append(_tr(f, [*cells, _text(f.get("reason", "")), _text(f.get("acts_on", ""))]))
    out.append(
        _table(
            ("factor", "value", "default", "plausible from", "to", "plausible", "why not", "acts on"), body
        )
    )
    out.append(
        f'<p>Upper surface: <b data-path="matched/upper_surface">{_e(m.get("upper_surface"))}</b>.</p>'
    )
    lim = m.get("coupling_limits", {})
    body = [
        _tr(None, [_text(" / ".join(str(k) for k in path[2:])), _cell(parent, key, path[:-1], "")])
        for path, parent, key in _flatten(lim, (*p0, "coupling_limits"))
    ]
    out.append("<p>Physical limits of the inertial coupling (Cauchy-Schwarz bounds, definiteness):</p>")
    out.append(_table(("item", "value"), body))
    body = []
    counts = m.get("counts", {})
    for section in ("table1", "table2", "figures", "total"):
        c = counts.get(section)
        if c is None:
            continue
        label = {"table1": "Table 1", "table2": "Table 2", "figures": "Figs. 3-4", "total": "total"}[section]
        body.append(
            _tr(
                None,
                [_text(label)]
                + [_cell(c, k, (*p0, "counts", section)) for k in ("pass", "miss", "not_judged")],
            )
        )
    out.append("<p>Marks of the paper-matched plant (apart from the first-principles counts):</p>")
    out.append(_table(("section", "pass", "miss", "not judged"), body))
    ft = m.get("force_table")
    if ft:
        rows = [_tr(None, [_text(k), _cell(ft, k, (*p0, "force_table"), "")]) for k in ft if k != "formats"]
        out.append(
            "<p>Its force table (keyed by the calibrated vehicle):</p>" + _table(("item", "value"), rows)
        )
    out.append(_table1(m, p0, '<h3 id="matched_table1">Paper-matched plant: Table 1</h3>'))
    out.append(_table2(m, p0, '<h3 id="matched_table2">Paper-matched plant: Table 2</h3>'))
    for fig, title in (("fig3", "Fig. 3 (nominal SCFDM)"), ("fig4", "Fig. 4 (perturbations, disturbances)")):
        intro = (
            "The same scenario on the paper-matched plant (the controller's design model is calibrated too)."
        )
        out.append(_figure(m, out_dir, fig, f"Paper-matched plant: {title}", intro, p0, level=3))
    return "".join(out)


def _choices(s: Mapping) -> str:
    body = []
    for c in s.get("modelling_choices", []):
        body.append(
            _tr(
                None,
                [
                    _text(c["topic"]),
                    _text(c["paper"]),
                    _text(c["ahv"]),
                    _text(c["why"]),
                    f"<td>{_doc_link(c['doc'])}</td>",
                ],
            )
        )
    return (
        '<h2 id="choices">Modelling choices the paper leaves open</h2>'
        "<p>How <code>ahv</code> settles each (the settings of this run); the measurements behind them "
        f"are in {_doc_link('force-model')}, {_doc_link('dynamics')} and {_doc_link('controller')}; "
        f"the comparison in {_doc_link('fidelity')}."
        "</p>" + _table(("topic", "paper", "ahv (this run)", "why / effect", "details"), body)
    )


def _flatten(node: Any, path: tuple) -> list[tuple[tuple, Mapping | list, Any]]:
    out = []
    items = node.items() if isinstance(node, Mapping) else enumerate(node)
    for k, v in items:
        if k == "formats":
            continue
        if isinstance(v, (Mapping, list)):
            out += _flatten(v, (*path, k))
        else:
            out.append(((*path, k), node, k))
    return out


def _provenance(s: Mapping) -> str:
    prov = s.get("provenance", {})
    body = []
    for path, parent, key in _flatten(prov, ("provenance",)):
        label = " / ".join(str(p) for p in path[1:])
        body.append(_tr(None, [_text(label), _cell(parent, key, path[:-1], "")]))
    tasks = []
    for i, t in enumerate(s.get("tasks", [])):
        p = ("tasks", i)
        tasks.append(
            _tr(
                {"id": t["name"]},
                [
                    _text(t["name"]),
                    _text(t["title"]),
                    _cell(t, "status", p, ""),
                    _cell(t, "seconds", p),
                    _text(t.get("error") or ""),
                ],
            )
        )
    return (
        '<h2 id="provenance">Provenance</h2>'
        + _table(("item", "value"), body)
        + "<p>Tasks (wall time per task):</p>"
        + _table(("task", "what", "status", "seconds", "error"), tasks)
    )


_OPENINGS = {
    "beyond": (
        '<h2 id="beyond">Beyond the paper: ptsmc_plus (not part of the reproduction)</h2>',
        "Not a verdict on the paper: a second built-in controller, <code>ptsmc_plus</code> (the paper's "
        "loops with a velocity reference limited by the estimated thrust margin and an altitude hold; "
        "docs/controller.md, &quot;Beyond the paper&quot;), and the paper's controller on the same scenario, "
        "fig3-plus (dV = +50 m/s, no alpha step, altitude held by ptsmc_plus only).",
    ),
    "tuned": (
        '<h3 id="tuned">Tuned: the paper\'s gains, ptsmc-robust and ptsmc_plus</h3>',
        "Is the paper's weakness on its own perturbations its gains or its structure? The paper's gains "
        "(Tables 3-4), the gains <code>ahv tune ptsmc-robust</code> found on fig4-mc's dispersions "
        "(docs/tuning.md) and <code>ptsmc_plus</code> fly the same plants: the paper's gains and "
        "ptsmc-robust on fig4 (campaigns fig4-corners and fig4-mc, their criteria), ptsmc_plus on its "
        "counterparts fig4-corners-plus and fig4-mc-plus (fig4-plus: 150-s runs, altitude held, its own "
        "criteria) and on fig3-plus for fig3.",
    ),
}
"""The heading and introduction of the "Beyond the paper" section and of its "Tuned" part."""


def _opening(s: Mapping, key: str, what: str) -> tuple[list[str], Any]:
    """A section's heading and introduction (:data:`_OPENINGS`), and its part of the summary (a "not run"
    note when absent)."""
    heading, intro = _OPENINGS[key]
    out, part = [heading, f"<p>{intro}</p>"], s.get(key)
    if not part:
        out.append(_not_run(what))
    return out, part


def _beyond(s: Mapping, out_dir: Path) -> str:
    """The "Beyond the paper" comparison: outside the paper's verdicts (no marks)."""
    out, b = _opening(s, "beyond", "Beyond the paper")
    if not b:
        return "".join(out) + _tuned(s, out_dir)
    out.append(_image(out_dir, b.get("png"), "fig3-plus: ptsmc vs ptsmc_plus"))
    labels = [k for k in (b.get("statuses") or {})]
    body = []
    for i, row in enumerate(b.get("rows", [])):
        cells = "".join(_cell(row, lab, ("beyond", "rows", i)) for lab in labels)
        body.append(f"<tr><td>{_e(row['metric'])}</td><td>{_e(row['unit'])}</td>{cells}</tr>")
    out.append(_table(("metric", "unit", *labels), body))
    out.append(_tuned(s, out_dir))
    return "".join(out)


def _span(parent: Mapping, key: str, path: Sequence) -> str:
    return f'<span data-path="{_e(path_text((*path, key)))}">{_e(cell_text(parent, key))}</span>'


def _rows_table(t: Mapping, part: str, first: str, labels: Mapping[str, str], unit: bool = True) -> str:
    """A table of ``t[part]``: the row's ``first`` field (and its unit), then one cell per controller."""
    body = []
    for i, row in enumerate(t[part]):
        path = ("tuned", part, i)
        cells = "".join(_cell(row, k, path, "num" if not isinstance(row[k], str) else "") for k in labels)
        head = _cell(row, first, path, "") + (_cell(row, "unit", path, "") if unit else "")
        body.append(f"<tr>{head}{cells}</tr>")
    return _table((first, *(("unit",) if unit else ()), *labels.values()), body)


def _tuned(s: Mapping, out_dir: Path) -> str:
    """The "Tuned" part of "Beyond the paper" (:mod:`ahv.report.tuned`; no marks)."""
    out, t = _opening(s, "tuned", "The tuned comparison")
    if not t:
        return "".join(out)
    labels = t["labels"]
    p = ("tuned",)
    out.append("<p>fig3 (no perturbation, no disturbance):</p>")
    out.append(_image(out_dir, t.get("fig3_png"), "fig3: the paper's gains, ptsmc-robust, ptsmc_plus"))
    out.append(_rows_table(t, "fig3_rows", "metric", labels))
    hold = (
        f"{_span(t, 'holdout_runs', p)} runs of fig4-mc's dispersions with seed "
        f"{_span(t, 'holdout_seed', p)} "
        "(the ptsmc-robust study's hold-out seed: runs the study never flew; <code>ahv reproduce "
        "--tuned-runs 1000</code> for its whole hold-out)"
    )
    if t.get("corner_rows") is None:
        out.append(
            f'<p class="note">fig4-corners and the fig4-mc hold-out ({hold}): not run in quick mode '
            "(100-s runs over three campaigns each); run <code>ahv reproduce</code> without --quick.</p>"
        )
        return "".join(out)
    passed = " · ".join(
        f"{_e(labels[k])}: {_span(t['corners_passed'], k, (*p, 'corners_passed'))}" for k in labels
    )
    out.append(f"<p>fig4-corners (the 8 corners of the Eq. (59) box): corners passed of "
               f"{_span(t, 'corners_total', p)}: {passed}.</p>")  # fmt: skip
    out.append(_rows_table(t, "corner_rows", "corner", labels, unit=False))
    if t.get("holdout_rows") is None:
        out.append(f'<p class="note">The hold-out ({hold}): not run.</p>')
        return "".join(out)
    out.append(f"<p>Hold-out: {hold}.</p>")
    out.append(_rows_table(t, "holdout_rows", "metric", labels))
    out.append("<p>Pass rate by the run's thrust margin (thrust factor - drag factor): where the drag "
               "exceeds the thrust, the throttle sits at its limit and no gain of the paper's structure "
               "follows the velocity step.</p>")  # fmt: skip
    out.append(_image(out_dir, t.get("holdout_png"), "hold-out pass rate by thrust margin"))
    body = []
    for i, row in enumerate(t["margin_rows"]):
        path = (*p, "margin_rows", i)
        body.append(f"<tr>{_cell(row, 'margin', path, '')}{_cell(row, 'runs', path)}"
                    + "".join(_cell(row, k, path) for k in labels) + "</tr>")  # fmt: skip
    out.append(_table(("thrust - drag", "runs", *labels.values()), body))
    return "".join(out)


def _files(s: Mapping) -> str:
    items = "".join(f'<li><a href="{_e(f)}">{_e(f)}</a></li>' for f in s.get("files", []))
    return f'<h2 id="files">Files</h2><ul>{items}</ul>'


def render_report(summary: Mapping[str, Any], out_dir: str | Path) -> str:
    """The HTML text of ``report.html`` for ``summary`` (figures read from ``out_dir`` and embedded).

    Parameters
    ----------
    summary : mapping
        The summary :func:`ahv.report.reproduce.reproduce` builds (complete or partial).
    out_dir : path-like
        The output directory holding the PNG files named in the summary.

    Returns
    -------
    str
        A complete HTML5 document.
    """
    out_dir = Path(out_dir)
    s = summary
    parts = [
        _header(s),
        _nav(),
        _table1(s),
        _table2(s),
        _envelope(s, out_dir),
        _figure(
            s,
            out_dir,
            "fig3",
            "Fig. 3: response of the SCFDM without disturbances and perturbation",
            "Steps dV = +50 m/s and dalpha = +1 deg at t = 0 from the M 8 / 26 km trim. Panels as the "
            "paper: (a) V, (b) alpha, (c) delta_e, (d) Phi, (e) q, (f) theta, (g) eta_f, (h) eta_a.",
        ),
        _figure(
            s,
            out_dir,
            "fig4",
            "Fig. 4: response of the SCFDM with disturbances and perturbation",
            "Fig. 3's commands with the Eq. (57)-(58) disturbances and the Eq. (59) perturbations. Panels "
            "as the paper, with (e) the altitude.",
        ),
        _figure(
            s,
            out_dir,
            "fig2",
            "Fig. 2: response curves of different methods and parameters",
            "The alpha-loop laws on Fig. 3's commands: parameter adaptive (the paper's) against "
            "uncertainty estimation with a large and a small learning gain.",
        ),
        _matched(s, out_dir),
        _beyond(s, out_dir),
        _choices(s),
        _provenance(s),
        _files(s),
    ]
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(s.get('title', 'ahv reproduction'))}</title>"
        f'<meta name="viewport" content="width=device-width, initial-scale=1"><style>{_CSS}</style></head>'
        f"<body>{''.join(parts)}</body></html>\n"
    )
