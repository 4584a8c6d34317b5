# Tolerances of `make report-diff`: a fresh metrics.json against the committed
# baseline. Rules are tried in order; the first whose pattern (fnmatch) matches
# "<metric>.<statistic>" (the key without "<dataset>.<method>.") applies.
#   abs/rel: |fresh - baseline| <= abs + rel * |baseline|
#   ratio:   baseline / ratio <= fresh <= baseline * ratio (timings, memory;
#            values under `floor` count as equal, too small to time reliably)
#   ignore:  not compared
rules:
  - {pattern: "*_vs_*.time.*", ignore: true}
  - {pattern: "*_vs_*.cpu_time.*", ignore: true}
  - {pattern: "*.t_statistic", ignore: true}
  - {pattern: "*.p_value", abs: 0.25}
  # Timings and memory: only the means are compared, loosely. Their spread,
  # intervals and paired tests over seeds are pure machine noise (a loaded
  # CI machine moves them by orders of magnitude) and are not compared.
  # Timings are net of numba compilation; the compile time itself depends
  # on the state of numba's cache (cold on a fresh clone) and is not
  # compared. Phases under 0.1 s are dominated by scheduler noise. CPU
  # times (cpu_time.*, every thread's, also net of compilation) likewise.
  - {pattern: "time.jit_compile_s.*", ignore: true}
  - {pattern: "time.*.mean", ratio: 4.0, floor: 0.1}
  - {pattern: "time.*", ignore: true}
  - {pattern: "cpu_time.*.mean", ratio: 4.0, floor: 0.1}
  - {pattern: "cpu_time.*", ignore: true}
  - {pattern: "memory.*.mean", ratio: 2.0, floor: 50.0}
  - {pattern: "memory.*", ignore: true}
  - {pattern: "*.n_seeds", abs: 0}
  - {pattern: "*.n_pairs", abs: 0}
  - {pattern: "*.std", abs: 0.01, rel: 0.25}
  - {pattern: "*", abs: 0.005, rel: 0.05}
