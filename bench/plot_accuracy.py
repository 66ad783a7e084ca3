#!/usr/bin/env python3
"""Plots the accuracy grid (accuracy_grid.json from bench/accuracy_grid) with gnuplot (Debian's
gnuplot-nox): RMSE / sqrt(CRLB) and NEES per cell against sqrt(CRLB), for the paper's triple
method and for the fit, with the targets drawn in. Usage: plot_accuracy.py DIR (reads and writes
there: accuracy_grid.json -> accuracy_grid.png)."""
import json
import os
import subprocess
import sys


def main(d):
    grid = json.load(open(os.path.join(d, "accuracy_grid.json")))
    cells = [c for c in grid["cells"] if c.get("fit_rmse_over_crlb") is not None]
    dat = os.path.join(d, "accuracy_grid.dat")
    with open(dat, "w") as f:
        f.write("# crlb_arcsec fit_ratio fit_nees triple_ratio triple_nees eligible\n")
        for c in cells:
            f.write(f"{c['crlb_sigma_arcsec']} {c['fit_rmse_over_crlb']} {c['fit_nees']} "
                    f"{c['triple_rmse_over_crlb']} {c['triple_nees']} {1 if c['eligible'] else 0}\n")
    png = os.path.join(d, "accuracy_grid.png")
    script = f"""
set terminal pngcairo size 1200,520 font 'Sans,10' noenhanced
set output '{png}'
set multiplot layout 1,2 title 'goniobias accuracy grid: {len(cells)} cells x {grid['trials_per_cell']} trials (seed {grid['seed']})'
set logscale x
set xlabel 'sqrt(CRLB) of S_beta [arcsec]'
set grid
set key top left
set ylabel 'RMSE / sqrt(CRLB)'
set yrange [0.8:2.2]
plot '{dat}' using 1:($6==1?$4:1/0) with points pt 7 ps 0.6 lc rgb '#d95f02' title 'triples (paper)', \\
     '' using 1:($6==1?$2:1/0) with points pt 7 ps 0.6 lc rgb '#1b9e77' title 'ML fit', \\
     1.10 with lines dt 2 lc rgb 'black' title 'target 1.10 (fit)'
set ylabel 'NEES = mean (error / reported sigma)^2'
set yrange [0:2]
plot '{dat}' using 1:($6==1?$5:1/0) with points pt 7 ps 0.6 lc rgb '#d95f02' title 'triples (paper)', \\
     '' using 1:($6==1?$3:1/0) with points pt 7 ps 0.6 lc rgb '#1b9e77' title 'ML fit', \\
     0.8 with lines dt 2 lc rgb 'black' title 'target band 0.8-1.25', \\
     1.25 with lines dt 2 lc rgb 'black' notitle
unset multiplot
"""
    subprocess.run(["gnuplot"], input=script, text=True, check=True)
    print(f"wrote {png}")


if __name__ == "__main__":
    main(sys.argv[1])
