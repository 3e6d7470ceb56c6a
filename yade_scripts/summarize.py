"""Print a Markdown table of YADE histories (any Python with h5py; no YADE needed).

    python3 yade_scripts/summarize.py validation/data/yade/*.h5
"""

import os
import sys

import h5py


def row(path):
    with h5py.File(path, "r") as f:
        y = f["yade"].attrs
        name = os.path.basename(path)
        n = int(y["particle_count"])
        cost = "%.0f s / %.2f us" % (y["wall_per_simulated_second"],
                                     1e6 * y["wall_per_particle_step"])
        if "before" in f["yade"]:
            b, a = f["yade/before"].attrs, f["yade/after"].attrs
            gam = ", ".join("%.2g" % g for g in y["gammas"])
            amp = ", ".join("%.3f" % (1e3 * x) for x in y["amplitudes"])
            return ("| %s | %d | %g Hz, Gamma %s (A %s mm), %.2f s + %.2f s rest | %s | "
                    "%.3f -> %.3f | %.0f -> %.0f | %.2f (%.2f %%) | "
                    "%.1f / %.1f / %.1f -> %.1f / %.1f / %.1f | %.3f (%.3f) | %.2f -> %.2f |"
                    % (name, n, y["frequency"], gam, amp, y["vibration_duration"],
                       y["rest_duration"], cost, b["solid_fraction"], a["solid_fraction"],
                       b["bulk_density"], a["bulk_density"], 1e3 * y["settlement"],
                       y["settlement_percent"], b["structure_angle_mean"],
                       b["structure_angle_median"], b["structure_angle_load_weighted"],
                       a["structure_angle_mean"], a["structure_angle_median"],
                       a["structure_angle_load_weighted"], b["floor_force_ratio"],
                       b["container_force_ratio"], b["apparent_K_lower"],
                       a["apparent_K_lower"]))
        r = f["yade/rest"].attrs
        return ("| %s | %d | deposit, settled in %.2f s, h %.1f mm | %s | %.3f | %.0f | - | "
                "%.1f / %.1f / %.1f | %.3f (%.3f) | %.2f |"
                % (name, n, y["settle_time"], 1e3 * r["surface_height"], cost,
                   r["solid_fraction"], r["bulk_density"], r["structure_angle_mean"],
                   r["structure_angle_median"], r["structure_angle_load_weighted"],
                   r["floor_force_ratio"], r["container_force_ratio"], r["apparent_K_lower"]))


def main(paths):
    print("| run | spheres | what | wall per simulated s / per particle-step | "
          "solid fraction | bulk density kg/m^3 | settlement mm (%) | "
          "structure angle mean / median / load-weighted, deg | "
          "floor force / weight (with wall friction) at rest | apparent K, lower bed |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for p in paths:
        print(row(p))


if __name__ == "__main__":
    main(sys.argv[1:])
