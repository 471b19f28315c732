# docs/accuracy.png from docs/accuracy.csv (written by bench_accuracy):
#   gnuplot bench/accuracy.gp                 (from the repository root)
#   gnuplot -e "csv='x.csv'; png='x.png'" bench/accuracy.gp
# Top row, one panel per flame: image error (MAE against the reference, 1/255)
# against the total time of a frame at 24 fps (simulating 1/24 s + rendering),
# one curve per knob, each varied alone from the preset's settings; the Pareto
# front over all of them; the chosen combination; the 1/255 budget.
# Bottom row: position error (RMS / flame height) against the simulation's
# time per simulated second, for the simulation knobs, and their front.
if (!exists("csv")) csv = "docs/accuracy.csv"
if (!exists("png")) png = "docs/accuracy.png"

set datafile separator ","
set terminal pngcairo size 1800,1050 font "DejaVu Sans,11"
set output png
set logscale xy
set grid xtics ytics mxtics mytics lc rgb "#dddddd"
set key top right font ",9" spacing 0.9 box opaque
set format y "10^{%L}"
set format x "10^{%L}"

# Column numbers of the CSV (its header names them).
FLAME = 1; CURVE = 3; SIMMS = 10; TOTALMS = 12; POS = 13; MAE = 17; FRONTIMG = 21; FRONTPOS = 22
# A column's value on the rows of flame f and curve c, else NaN (skipped).
sel(f, c, col) = (strcol(FLAME) eq f && strcol(CURVE) eq c) ? column(col) : NaN
front(f, flag, col) = (strcol(FLAME) eq f && column(flag) == 1) ? column(col) : NaN

# The Pareto fronts, sorted by cost: the front's rows of each flame into a
# datablock of their own ($FI1..3: image, $FP1..3: position), then sorted by
# `smooth unique` when plotted (it sorts within a block of valid points only).
FLAMES = "candle bonfire large"
do for [k=1:3] {
    f = word(FLAMES, k)
    do for [kind in "I P"] {
        set table $T
        if (kind eq "I") {
            plot csv using (front(f,FRONTIMG,TOTALMS)):(front(f,FRONTIMG,MAE)) with table
        } else {
            plot csv using (front(f,FRONTPOS,SIMMS)):(front(f,FRONTPOS,POS)) with table
        }
        unset table
        eval sprintf("set print $F%s%d", kind, k)
        do for [i=1:|$T|] {
            if (strstrt($T[i], "nan") == 0) { print sprintf("%s,%s", word($T[i], 1), word($T[i], 2)) }
        }
        unset print
    }
}

set multiplot layout 2,3 title "flame3d: what accuracy costs (bench/accuracy.cpp; one knob at a time from each preset's settings)" font ",14"

do for [k=1:3] {
    f = word(FLAMES, k)
    FI = sprintf("$FI%d", k)
    set key bottom right
    set yrange [0.02:*]
    set title sprintf("%s: image error against time per frame", f)
    set xlabel "total time per frame at 24 fps, ms (simulate 1/24 s + render)"
    set ylabel "image MAE against the reference, 1/255"
    plot csv using (sel(f,"Euler",TOTALMS)):(sel(f,"Euler",MAE)) with linespoints pt 7 ps 1.0 lc rgb "#1f77b4" title "Euler, substep 1/24..1/192", \
         ''  using (sel(f,"RK2",TOTALMS)):(sel(f,"RK2",MAE)) with linespoints pt 5 ps 1.0 lc rgb "#2ca02c" title "RK2, substep", \
         ''  using (sel(f,"RK4",TOTALMS)):(sel(f,"RK4",MAE)) with linespoints pt 9 ps 1.2 lc rgb "#9467bd" title "RK4, substep", \
         ''  using (sel(f,"theta",TOTALMS)):(sel(f,"theta",MAE)) with linespoints pt 11 ps 1.2 lc rgb "#8c564b" title "theta 0 (exact)..1.2", \
         ''  using (sel(f,"K",TOTALMS)):(sel(f,"K",MAE)) with linespoints pt 13 ps 1.2 lc rgb "#ff7f0e" title "K = 3..32 triangles", \
         ''  using (sel(f,"samples",TOTALMS)):(sel(f,"samples",MAE)) with linespoints pt 15 ps 1.2 lc rgb "#17becf" title "samples 1, 4, 16", \
         ''  using (sel(f,"K",TOTALMS)):(sel(f,"K",MAE)):(sprintf("%d", column(8))) with labels offset 0,-1 font ",8" tc rgb "#ff7f0e" notitle, \
         FI using 1:2 smooth unique with lines lw 6 lc rgb "#80ff0000" title "Pareto front", \
         csv using (front(f,FRONTIMG,TOTALMS)):(front(f,FRONTIMG,MAE)) with points pt 6 ps 2.2 lw 2 lc rgb "red" notitle, \
         csv using (sel(f,"chosen",TOTALMS)):(sel(f,"chosen",MAE)) with points pt 3 ps 3 lw 2 lc rgb "black" title "chosen combination", \
         1 with lines dt 2 lw 2 lc rgb "black" title "1/255 budget"
}

do for [k=1:3] {
    f = word(FLAMES, k)
    FP = sprintf("$FP%d", k)
    set key bottom left
    set yrange [*:*]
    set title sprintf("%s: particle position error against simulation time", f)
    set xlabel "simulation time per simulated second, ms (one thread)"
    set ylabel "position RMS / flame height"
    plot csv using (sel(f,"Euler",SIMMS)):(sel(f,"Euler",POS)) with linespoints pt 7 ps 1.0 lc rgb "#1f77b4" title "Euler", \
         ''  using (sel(f,"RK2",SIMMS)):(sel(f,"RK2",POS)) with linespoints pt 5 ps 1.0 lc rgb "#2ca02c" title "RK2", \
         ''  using (sel(f,"RK4",SIMMS)):(sel(f,"RK4",POS)) with linespoints pt 9 ps 1.2 lc rgb "#9467bd" title "RK4", \
         ''  using (sel(f,"Euler",SIMMS)):(sel(f,"Euler",POS)):(sprintf("1/%.0f", 1/column(6))) with labels offset 0,-1 font ",8" tc rgb "#1f77b4" notitle, \
         ''  using (sel(f,"theta",SIMMS)):(sel(f,"theta",POS)) with linespoints pt 11 ps 1.2 lc rgb "#8c564b" title "theta (Euler 1/24)", \
         FP using 1:2 smooth unique with lines lw 6 lc rgb "#80ff0000" title "Pareto front", \
         csv using (front(f,FRONTPOS,SIMMS)):(front(f,FRONTPOS,POS)) with points pt 6 ps 2.2 lw 2 lc rgb "red" notitle, \
         csv using (sel(f,"chosen",SIMMS)):(sel(f,"chosen",POS)) with points pt 3 ps 3 lw 2 lc rgb "black" title "chosen combination"
}
unset multiplot
