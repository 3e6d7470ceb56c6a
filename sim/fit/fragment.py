"""Fitted values as a TOML fragment: nested tables of the fitted keys (``sim fit -o FIT.toml``)."""

from sim.scene.load import toml_value


def fragment_toml(result, header=()):
    """TOML text of the fitted values, one table per section, standard errors as comments.

    Parameters
    ----------
    result : dict  a :func:`sim.fit.fit` result (``parameters`` {key: {value, stderr, unit}})
    header : sequence of str  comment lines put first (without the ``#``)

    Returns
    -------
    str  e.g. ``[material]\\nunit_area_rigidity = 663000.0  # +- 310.0 N/m per m^2``; a
        top-level key comes before the tables, a deeper key under its full dotted table
    """
    lines = [f"# {line}" if line else "#" for line in header]
    tables = {}
    for key, entry in result["parameters"].items():
        table, _, name = key.rpartition(".")
        tables.setdefault(table, []).append((name, entry))
    for table in sorted(tables, key=lambda t: (t != "", list(tables).index(t))):
        if table:
            lines.append("")
            lines.append(f"[{table}]")
        for name, entry in tables[table]:
            unit = f" {entry['unit']}" if entry.get("unit") else ""
            note = "" if entry.get("stderr") is None else f"  # +- {entry['stderr']:.3g}{unit}"
            lines.append(f"{name} = {toml_value(float(entry['value']))}{note}")
    return "\n".join(lines).lstrip("\n") + "\n"
