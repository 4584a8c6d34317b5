# Stage 2: every method on every dataset with every seed.


wildcard_constraints:
    method=r"[a-z][a-z0-9_]{0,39}",
    seed=r"\d+",


rule run_method:
    input:
        dataset_mcap,
    output:
        estimate=f"{RESULTS}/runs/{{dataset}}/{{method}}/seed{{seed}}/estimate.mcap",
        maps=f"{RESULTS}/runs/{{dataset}}/{{method}}/seed{{seed}}/maps.npz",
        info=f"{RESULTS}/runs/{{dataset}}/{{method}}/seed{{seed}}/run.json",
    conda:
        "envs/mrslam.yaml"
    log:
        f"{RESULTS}/logs/run/{{dataset}}/{{method}}/seed{{seed}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/run/{{dataset}}/{{method}}/seed{{seed}}.tsv"
    # Measured (tests/benchmarks/RESULTS.md, "Cluster runs": peak RSS from
    # run.json, wall time on a loaded machine where a job got 0.1-0.3 CPU,
    # CPU time from the benchmark files):
    #   odometry, ukf, ekf: <= 674 MB, 194 s wall, 16 s CPU (mrclam6);
    #   rbpf:   p10 400 MB, 85 s; p30 622 MB, 197 s; p100 1691 MB, 551 s
    #           (ap_hill; 89 s CPU);
    #   hybrid: p10 538 MB, 378 s; p30 1362 MB, 593 s (ap_hill / intel);
    #   howard: p10 436 MB, 146 s; p30 544 MB, 394 s (ap_hill).
    # Requests: 1500 MB + 60 MB per particle (p100: 7500 MB, 1.8x hybrid
    # p100 extrapolated from p10/p30), 15 min + 1 min per 2 particles (>= 3x
    # the loaded wall times, >= 20x the CPU times), both doubled on a retry.
    # One core: the runs are independent, so a job per core is the best use
    # of a node. Every rule gives numba as many threads as it declares
    # (NUMBA_NUM_THREADS): more threads than cores spin, and the spinning
    # counts as the process's CPU time, which the timing claims use.
    threads: 1
    resources:
        mem_mb=lambda wc, attempt: attempt * (1500 + 60 * particles(wc)),
        runtime=lambda wc, attempt: attempt * (15 + particles(wc) // 2),
    params:
        cli=CLI,
        code=CODE["run"],
        method_config=lambda wc: json.dumps(config["methods"][wc.method], sort_keys=True),
    shell:
        "NUMBA_NUM_THREADS={threads} {params.cli} run --method {wildcards.method} --method-config {params.method_config:q} "
        "--seed {wildcards.seed} --mcap {input} --out-dir $(dirname {output.info}) 2> {log}"
