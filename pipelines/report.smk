# Stage 4: statistics over seeds, claims, figures, report.


rule report:
    input:
        all_evaluations(),
        sensitivity_input(),
        f"{RESULTS}/mcap/summary.md",
    output:
        directory(f"{RESULTS}/report"),
    conda:
        "envs/mrslam.yaml"
    log:
        f"{RESULTS}/logs/report.log",
    benchmark:
        f"{RESULTS}/benchmarks/report.tsv"
    # Requests from the measured jobs (tests/benchmarks/RESULTS.md, "Cluster
    # runs"). It reads one seed per dataset, so it grows with datasets x
    # methods, not with seeds. One core.
    threads: 1
    resources:
        mem_mb=4000,
        runtime=60,
    params:
        cli=CLI,
        code=CODE["report"],
        results=lambda wildcards, input: str(Path(input[-1]).parent.parent),
        comparisons=json.dumps(config.get("comparisons", [])),
        variants=json.dumps(VARIANTS),
        study=lambda wc, input: " ".join(f"--sensitivity {p}" for p in sensitivity_input()),
        digests=json.dumps({k: CODE[k] for k in ("convert", "run", "evaluate")}),
    shell:
        "NUMBA_NUM_THREADS={threads} {params.cli} report --results {params.results} --comparisons {params.comparisons:q} "
        "--variants {params.variants:q} {params.study} --code {params.digests:q} --out {output} {input} 2> {log}"
