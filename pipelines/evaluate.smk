# Stage 3: metrics of each run against ground truth (evo).


rule evaluate_run:
    input:
        mcap=dataset_mcap,
        info=f"{RESULTS}/runs/{{dataset}}/{{method}}/seed{{seed}}/run.json",
        estimate=f"{RESULTS}/runs/{{dataset}}/{{method}}/seed{{seed}}/estimate.mcap",
        maps=f"{RESULTS}/runs/{{dataset}}/{{method}}/seed{{seed}}/maps.npz",
    output:
        f"{RESULTS}/eval/{{dataset}}/{{method}}/seed{{seed}}.json",
    conda:
        "envs/mrslam.yaml"
    log:
        f"{RESULTS}/logs/evaluate/{{dataset}}/{{method}}/seed{{seed}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/evaluate/{{dataset}}/{{method}}/seed{{seed}}.tsv"
    # Measured: at most 641 MB max_rss and 114 s wall (mrclam6, 13 s CPU, on
    # a loaded machine); particle-filter runs <= 136 MB, 43 s. One core.
    threads: 1
    resources:
        mem_mb=lambda wc, attempt: attempt * 1500,
        runtime=lambda wc, attempt: attempt * 10,
    params:
        cli=CLI,
        code=CODE["evaluate"],
    shell:
        "NUMBA_NUM_THREADS={threads} {params.cli} evaluate --mcap {input.mcap} --run-dir $(dirname {input.info}) --out {output} 2> {log}"
