# docs/performance.png from docs/performance.csv (written by bench_scaling):
#   gnuplot bench/performance.gp                 (from the repository root)
#   gnuplot -e "csv='x.csv'; png='x.png'" bench/performance.gp
# Time per step of 1/24 s against the number of live particles, log-log, one
# curve a part, one thread (solid) and two threads (dashed), with the lines
# of slope 1, 2 and N log N through the first point of reference.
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

PART = 1; THREADS = 2; N = 3; MS = 4
sel(p, t) = (strcol(PART) eq p && column(THREADS) == t && column(MS) > 0) ? column(MS) : NaN

parts = "update vortices buoyancy interaction_exact interaction_bh render_512"
titles = "update|vortices|buoyancy|interaction, exact|interaction, Barnes-Hut θ = 0.5|render 512²"
colors = "#777777 #1f77b4 #2ca02c #d62728 #ff7f0e #9467bd"
title_of(i) = system(sprintf("echo '%s' | cut -d'|' -f%d", titles, i))

plot for [i=1:words(parts)] csv using (column(N)):(sel(word(parts, i), 1)) \
       with linespoints lw 2 pt 7 ps 0.9 lc rgb word(colors, i) title title_of(i), \
     for [i=1:words(parts)] csv using (column(N)):(sel(word(parts, i), 2)) \
       with linespoints lw 1.5 dt 2 pt 6 ps 0.9 lc rgb word(colors, i) notitle, \
     1e-5 * x with lines lc rgb "#bbbbbb" dt 3 title "slope 1", \
     1e-8 * x * x with lines lc rgb "#888888" dt 3 title "slope 2"
