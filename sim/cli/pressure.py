"""Lateral wall pressure of a scene or a history: Janssen plus the vibration-induced parts (Ch. 5).

``--json`` prints one object (:func:`sim.loads.api.pressure`): ``height`` (m above the
floor, per layer, top first), ``depth``, ``consolidation`` (m), ``janssen``,
``contact_change``, ``expansion``, ``total`` (Pa, per layer), ``windowed``
{``height``, ``janssen``, ``total``} (means over ``loads.window`` layers), ``average``
{``janssen``, ``total``} (Pa), ``k``, ``k_method``, ``wall_friction``, ``window``,
``consolidation_total`` (m), ``consolidation_scale``, ``source`` ("steady" |
"history"). Reading a history never changes it: the profiles are stored only when
asked, with ``-o OUT.h5`` (a new file with a ``/pressure`` group, see
:func:`sim.loads.api.write_pressure`; never the history or scene being read, an
existing file only with ``--force``).
"""

import sys

from sim.cli import add_set_option, json_line
from sim.loads.api import pressure, write_pressure


def add_args(parser):
    parser.add_argument("source", metavar="SCENE|HISTORY.h5",
                        help="named scene, .toml file (consolidation by the steady solver) or history (.h5: "
                             "its last consolidation record)")
    add_set_option(parser, "loads.k_method=\"en1991-4\"")
    parser.add_argument("-o", "--output", metavar="OUT.h5",
                        help="also store the profiles in this new HDF5 file (group /pressure); the input is never "
                             "written")
    parser.add_argument("--force", action="store_true", help="replace an existing -o file")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def run(args):
    out = pressure(args.source, args.overrides)
    text = json_line(out) if args.json else None
    if args.output is not None:
        write_pressure(args.output, out, force=args.force, protect=[args.source])
        print(f"sim pressure: wrote {args.output}", file=sys.stderr)
    if args.json:
        print(text)
        return 0
    print(f"{out['scene']}: K {out['k']:.4f} ({out['k_method']}), wall friction {out['wall_friction']:.4f}, "
          f"consolidation {out['consolidation_total'] * 1e3:.4g} mm ({out['source']}, "
          f"scale {out['consolidation_scale']:.4g})", file=sys.stderr)
    w = out["windowed"]
    print(f"{'height (m)':>10} {'janssen (Pa)':>13} {'total (Pa)':>11}")
    for y, p0, p in zip(w["height"], w["janssen"], w["total"]):
        print(f"{y:10.4f} {p0:13.2f} {p:11.2f}")
    a = out["average"]
    where = ("over all layers" if out["heights"] is None
             else f"at the {len(out['heights'])} heights of loads.heights, "
                  + ", ".join(f"{h:g}" for h in out["heights"]) + " m")
    print(f"average ({where}): janssen {a['janssen']:.2f} Pa, total {a['total']:.2f} Pa")
    return 0
