# docs/performance.png from docs/performance.csv (written by bench_scaling):
#   gnuplot bench/performance.gp                 (from the repository root)
#   gnuplot -e "csv='x.csv'; png='x.png'" bench/performance.gp
# Time per step of 1/24 s against the number of live particles, log-log, one
# curve a part, one thread (solid, filled) and two threads (dashed, open),
# with lines of slope 1 and 2 for reference.
if (!exists("csv")) csv = "docs/performance.csv"
if (!exists("png")) png = "docs/performance.png"

set datafile separator ","
set terminal pngcairo size 1100,760 font "DejaVu Sans,11"
set output png
set logscale xy
set grid xtics ytics mxtics mytics lc rgb "#dddddd"
set key top left font ",10" box opaque
set format y "10^{%L}"
set format x "10^{%L}"
set xrange [70:1.4e6]
set xlabel "live particles N"
set ylabel "ms per step of 1/24 s (median)"
set title "flame3d: the cost of each part of a step against N (Euler, one force evaluation a step)"

# The rows of one part on one thread count, in the CSV's order (N rising):
# consecutive points, so that each curve is one line.
rows(p, t) = sprintf("< grep '^%s,%d,' %s", p, t, csv)

parts = "update vortices buoyancy interaction_exact interaction_bh render_512"
titles = "update (births, census, deaths)|vortices|buoyancy|interaction, exact|interaction, Barnes-Hut θ = 0.5|render 512² (splats as large as the candle ones)"
colors = "#777777 #1f77b4 #2ca02c #d62728 #ff7f0e #9467bd"
title_of(i) = system(sprintf("echo '%s' | cut -d'|' -f%d", titles, i))

plot for [i=1:words(parts)] rows(word(parts, i), 1) using 3:($4 > 0 ? $4 : NaN) \
       with linespoints lw 2 pt 7 ps 0.9 lc rgb word(colors, i) title title_of(i), \
     for [i=1:words(parts)] rows(word(parts, i), 2) using 3:($4 > 0 ? $4 : NaN) \
       with linespoints lw 1.5 dt 2 pt 6 ps 0.9 lc rgb word(colors, i) notitle, \
     1e-5 * x with lines lc rgb "#bbbbbb" dt 3 title "slope 1 (O(N))", \
     1e-8 * x * x with lines lc rgb "#888888" dt 3 title "slope 2 (O(N²))"
