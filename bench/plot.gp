# Plots the meshquery/reference speedups of one bench run (the TSV written by meshquery_bench --mq_tsv).
#   gnuplot -e "in='ratios.tsv'; out='ratios.png'; title='...'" bench/plot.gp
# Bars: speedup (log scale), green where the issue's target is met, red where not, blue where there is none;
# black diamonds: the targets.
if (!exists("in")) in = 'ratios.tsv'
if (!exists("out")) out = 'ratios.png'
if (!exists("title")) title = 'meshquery speedup over the reference (same work, same run)'
set datafile separator "\t"
stats in using 2 skip 1 nooutput
n = STATS_records
set terminal pngcairo noenhanced size 1400, (160 + 16 * n) font ",9"
set output out
set title title
set logscale x
set xrange [0.01:100]
set yrange [n:-1]
set xtics (0.01, 0.03, 0.1, 0.3, 1, 3, 10, 30, 100)
set grid xtics
set xlabel 'speedup = reference time / meshquery time  (> 1: meshquery faster)'
unset key
set style fill solid 0.8 noborder
set ytics font ",8"
set arrow from 1, graph 0 to 1, graph 1 nohead lw 1.5 lc rgb "black"
plot in skip 1 using (0.01):0:(0.01):(column(2)):($0-0.35):($0+0.35):ytic(1) \
        with boxxyerror lc rgb "#4682b4", \
     '' skip 1 using (column(3) > 0 && column(4) == 1 ? column(2) : 1/0):0:(0.01):(column(2)):($0-0.35):($0+0.35) \
        with boxxyerror lc rgb "#2e8b57", \
     '' skip 1 using (column(4) == 0 ? column(2) : 1/0):0:(0.01):(column(2)):($0-0.35):($0+0.35) \
        with boxxyerror lc rgb "#cc3333", \
     '' skip 1 using (column(3) > 0 ? column(3) : 1/0):0 with points pt 13 ps 1.2 lc rgb "black"
