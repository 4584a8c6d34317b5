# Stage 1: raw robot logs -> canonical MCAP, one file per dataset and data
# realisation (results/mcap/<dataset>/r<k>.mcap; docs/evaluation.md, "Report and claims").


wildcard_constraints:
    dataset=r"[a-z][a-z0-9_]{0,39}",


# Datasets with data realisations (simulated ones, and recorded ones whose
# odometry or detections are synthesised) get them a chunk per job, realisation
# k for the runs with seed k (pipelines/chunk.py); recorded data with their
# own noise have one realisation and a job of their own (rule convert).
for _chunk in SEED_CHUNKS:

    rule:
        name:
            f"simulate_{chunk_label(_chunk)}"
        input:
            lambda wc: sorted(str(p) for p in ENTRIES[wc.dataset].folder.glob("*.yaml")),
        output:
            [directory(d) for d in raw_dirs(_chunk)],
        log:
            chunk=f"{RESULTS}/logs/simulate/{{dataset}}/{chunk_label(_chunk)}.log",
            each=[f"{RESULTS}/logs/simulate/{{dataset}}/r{k}.log" for k in _chunk],
        benchmark:
            f"{RESULTS}/benchmarks/simulate/{{dataset}}/{chunk_label(_chunk)}.tsv"
        wildcard_constraints:
            dataset=dataset_names(SIMULATED),
        conda:
            "envs/mrslam.yaml"
        # Requests per realisation from the measured jobs (tests/benchmarks/
        # RESULTS.md, "Cluster runs"), the time times the realisations; one core.
        threads: 1
        resources:
            mem_mb=512,
            runtime=chunk_runtime(_chunk, lambda wc: 2),
        params:
            cli=CLI,
            code=lambda wc: CODE["convert"] + data_digest(wc),
            dataset=variant_option,
            realisations=" ".join(map(str, _chunk)),
        shell:
            "NUMBA_NUM_THREADS={threads} {params.cli} simulate {params.dataset} --realisation {params.realisations} "
            "--out {output} --log {log.each} 2> {log.chunk}"

    rule:
        name:
            f"convert_{chunk_label(_chunk)}"
        input:
            chunk_raw_input(_chunk),
        output:
            chunk_mcap_outputs(_chunk),
        log:
            chunk=f"{RESULTS}/logs/convert/{{dataset}}/{chunk_label(_chunk)}.log",
            each=[f"{RESULTS}/logs/convert/{{dataset}}/r{k}.log" for k in _chunk],
        benchmark:
            f"{RESULTS}/benchmarks/convert/{{dataset}}/{chunk_label(_chunk)}.tsv"
        wildcard_constraints:
            dataset=dataset_names(REALISED),
        conda:
            "envs/mrslam.yaml"
        # Requests per realisation from the measured jobs (tests/benchmarks/
        # RESULTS.md, "Cluster runs"), the time times the realisations; one core.
        threads: 1
        resources:
            mem_mb=512,
            runtime=chunk_runtime(_chunk, lambda wc: 3),
        params:
            cli=CLI,
            code=lambda wc: CODE["convert"] + data_digest(wc),
            dataset=variant_option,
            root=DATA_ROOT,
            realisations=" ".join(map(str, _chunk)),
            raw=lambda wc, input: (
                f"--raw {input}" if ENTRIES[wc.dataset].simulated else ""
            ),
        shell:
            "NUMBA_NUM_THREADS={threads} {params.cli} convert {params.dataset} --realisation {params.realisations} "
            "--data-root {params.root} {params.raw} --out {output} --log {log.each} 2> {log.chunk}"


rule convert:
    input:
        lambda wc: [
            str(p) for p in registry.input_paths(ENTRIES[wc.dataset], DATA_ROOT)
        ],
    output:
        f"{RESULTS}/mcap/{{dataset}}/r1.mcap",
    log:
        f"{RESULTS}/logs/convert/{{dataset}}/r1.log",
    benchmark:
        f"{RESULTS}/benchmarks/convert/{{dataset}}/r1.tsv"
    wildcard_constraints:
        dataset=dataset_names([n for n in AVAILABLE if n not in REALISED]),
    conda:
        "envs/mrslam.yaml"
    # Requests from the measured jobs (tests/benchmarks/RESULTS.md, "Cluster runs").
    threads: 1
    resources:
        mem_mb=512,
        runtime=15,
    params:
        cli=CLI,
        code=lambda wc: CODE["convert"] + data_digest(wc),
        dataset=variant_option,
        root=DATA_ROOT,
    shell:
        "NUMBA_NUM_THREADS={threads} {params.cli} convert {params.dataset} --data-root {params.root} "
        "--out {output} 2> {log}"


rule conversion_summary:
    input:
        # one realisation describes each dataset (the others differ only in
        # noise): the first seed's, which exists whatever seeds are run
        [seed_mcap(d, min(SEEDS)) for d in AVAILABLE],
    output:
        f"{RESULTS}/mcap/summary.md",
    log:
        f"{RESULTS}/logs/summary.log",
    benchmark:
        f"{RESULTS}/benchmarks/summary.tsv"
    conda:
        "envs/mrslam.yaml"
    # Requests from the measured jobs (tests/benchmarks/RESULTS.md, "Cluster runs").
    threads: 1
    resources:
        mem_mb=256,
        runtime=5,
    params:
        cli=CLI,
        code=CODE["summary"],
        skipped=" ".join(MISSING),
    shell:
        "NUMBA_NUM_THREADS={threads} {params.cli} summary --out {output} {input} "
        "$( [ -n '{params.skipped}' ] && echo --skipped {params.skipped} ) 2> {log}"
