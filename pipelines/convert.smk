# Stage 1: raw robot logs -> canonical MCAP, one file per dataset and data
# realisation (results/mcap/<dataset>/r<k>.mcap; README, "Report and claims").


wildcard_constraints:
    dataset=r"[a-z][a-z0-9_]{0,39}",
    realisation=r"[1-9]\d*",


rule simulate:
    input:
        lambda wc: sorted(str(p) for p in ENTRIES[wc.dataset].folder.glob("*.yaml")),
    output:
        directory(f"{RESULTS}/raw/{{dataset}}/r{{realisation}}"),
    conda:
        "envs/mrslam.yaml"
    log:
        f"{RESULTS}/logs/simulate/{{dataset}}/r{{realisation}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/simulate/{{dataset}}/r{{realisation}}.tsv"
    # Measured (tests/benchmarks/RESULTS.md, "Cluster runs"): at most 214 MB
    # max_rss (vicon_lab), 12.5 s wall (landmark_field, 2.6 s CPU), one core.
    threads: 1
    resources:
        mem_mb=512,
        runtime=10,
    params:
        cli=CLI,
        code=lambda wc: CODE["convert"] + data_digest(wc),
        dataset=variant_option,
    shell:
        "NUMBA_NUM_THREADS={threads} {params.cli} simulate {params.dataset} --realisation {wildcards.realisation} --out {output} 2> {log}"


rule convert:
    input:
        raw_input,
    output:
        f"{RESULTS}/mcap/{{dataset}}/r{{realisation}}.mcap",
    conda:
        "envs/mrslam.yaml"
    log:
        f"{RESULTS}/logs/convert/{{dataset}}/r{{realisation}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/convert/{{dataset}}/r{{realisation}}.tsv"
    # Measured: at most 120 MB max_rss (ap_hill), 88 s wall (mrclam6, 15 s
    # CPU, on a loaded machine), one core.
    threads: 1
    resources:
        mem_mb=512,
        runtime=15,
    params:
        cli=CLI,
        code=lambda wc: CODE["convert"] + data_digest(wc),
        dataset=variant_option,
        root=DATA_ROOT,
        raw=lambda wc: f"--raw {RESULTS}/raw/{wc.dataset}/r{wc.realisation}" if ENTRIES[wc.dataset].simulated else "",
    shell:
        "NUMBA_NUM_THREADS={threads} {params.cli} convert {params.dataset} --realisation {wildcards.realisation} --data-root {params.root} "
        "{params.raw} --out {output} 2> {log}"


rule conversion_summary:
    input:
        # realisation 1 describes each dataset (the others differ only in noise)
        expand(f"{RESULTS}/mcap/{{dataset}}/r1.mcap", dataset=AVAILABLE),
    output:
        f"{RESULTS}/mcap/summary.md",
    conda:
        "envs/mrslam.yaml"
    log:
        f"{RESULTS}/logs/summary.log",
    benchmark:
        f"{RESULTS}/benchmarks/summary.tsv"
    # Measured: 30 MB max_rss, 0.9 s wall.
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
