"""Arch-destruction vibrator criteria and optimal frequencies of a hopper bin (Ch. 7, 8).

``--json`` prints one object: ``criteria``, a list of {``frequency`` (Hz),
``damping_ratio``, ``mode_product`` (U_ij U_1j), ``mode_frequency`` (Hz, nearest
natural frequency), ``required_acceleration`` (m/s^2, vibrator amplitude,
Eq. 7-26 rectangular / 7-27 circular outlet, H(alpha) of Eq. 7-23 with alpha in
degrees, h = material height above the arch), ``thrust`` (N, Eq. 7-28)}; the
same lists from both sources, ``criteria_table`` (the scene's
``arch.mode_products``, Table 7-1) and ``criteria_modes`` (the chain's own
mass-normalised modes), ``products`` (which one ``criteria`` is: ``--modes``
or ``arch.use_modes`` chooses ``modes``); ``corrective_factor``,
``material_height`` (m), ``arch_layer_height`` (m); and the Ch. 8 selection,
``natural_frequencies`` (Hz), ``peak_heights`` (m, first two peaks of each mode
above the outlet), ``optimal_frequencies`` (Hz) and ``optimal_peaks``. The numbers
come from :func:`sim.arch.api.arch`; this module only formats them. ``--time-domain``
adds ``time_domain_check``: each candidate frequency run with modal damping, the arch
layer's acceleration amplitude per unit floor acceleration beside the exact steady
state and Eq. (7-25)'s resonant factor (:mod:`sim.arch.timedomain`).
"""

import sys

from sim.arch.api import arch
from sim.cli import add_set_option, json_line
from sim.scene import load_scene


def add_args(parser):
    parser.add_argument("scene", metavar="SCENE", help="named scene or path to a .toml file with an [arch] table")
    parser.add_argument("--modes", action="store_true",
                        help="criteria from the chain's own modes instead of arch.mode_products (Table 7-1)")
    parser.add_argument("--time-domain", action="store_true",
                        help="also run each candidate frequency in the time domain (modal damping) and report the "
                        "arch layer's acceleration per unit floor acceleration")
    add_set_option(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _table(title, rows):
    print(title)
    print("  f (Hz)    xi   U_ij U_1j  mode (Hz)   a_v (m/s^2)   thrust (N)")
    for r in rows:
        print(f"  {r['frequency']:6.1f} {r['damping_ratio']:5.3f} {r['mode_product']:10.4g} {r['mode_frequency']:10.2f} "
              f"{r['required_acceleration']:12.4g} {r['thrust']:12.4g}")


#: the two sources of U_ij U_1j count as agreeing when their accelerations are within this factor
SOURCES_AGREE = 2.0


def run(args):
    out = arch(load_scene(args.scene, args.overrides), use_modes=True if args.modes else None,
               time_domain=args.time_domain)
    if args.json:
        print(json_line(out))
        return 0
    print(f"{out['scene']}: H(alpha) = {out['corrective_factor']:.4g}, material above the arch "
          f"h = {out['material_height']:.4g} m, arch layer at {out['arch_layer_height'] * 1e3:.4g} mm",
          file=sys.stderr)
    if "criteria_table" in out:
        _table("U_ij U_1j from the scene (arch.mode_products):" + ("  <- criteria" * (out["products"] == "table")),
               out["criteria_table"])
    _table("U_ij U_1j from the chain's modes:" + ("  <- criteria" * (out["products"] == "modes")),
           out["criteria_modes"])
    ratio = out.get("source_ratio")
    if ratio and not all(1 / SOURCES_AGREE <= abs(r) <= SOURCES_AGREE for r in ratio):
        lo, hi = min(map(abs, ratio)), max(map(abs, ratio))
        print(f"note: the two sources of U_ij U_1j disagree: the chain's modes ask {lo:.3g}-{hi:.3g} times the "
              "acceleration of the scene's arch.mode_products; only one can hold. On feed-hopper-bin Table 7-1's "
              "products reproduce the measured Table 7-2, while the chain's own dynamics (--time-domain) follow its "
              "modes (validation/report/arch.md)", file=sys.stderr)
    peaks = ", ".join(f"{f:.4g} Hz ({' / '.join(f'{h * 1e3:.4g}' for h in p)} mm)"
                      for f, p in zip(out["optimal_frequencies"], out["optimal_peaks"]))
    print(f"optimal frequencies (a first or second peak within {out['peak_tolerance'] * 1e3:.3g} mm of the arch): "
          f"{peaks or 'none'}")
    if "time_domain_check" in out:
        print("time domain (modal damping): arch-layer acceleration per unit floor acceleration")
        print("  f (Hz)    xi   run    exact   Eq. 7-25 table   Eq. 7-25 modes")
        for r in out["time_domain_check"]:
            print(f"  {r['frequency']:6.1f} {r['damping_ratio']:5.3f} {r['peak_acceleration_ratio']:7.4g} "
                  f"{r['frequency_domain']:7.4g} "
                  + (f"{r['modal_prediction_table']:12.4g}" if "modal_prediction_table" in r else f"{'-':>12}")
                  + f" {r['modal_prediction_modes']:14.4g}")
    return 0
