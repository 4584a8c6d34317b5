# Stage 4: statistics over seeds, claims, figures, report.

# What `snakemake --report` shows of the report folder, and where: the page
# itself ("Report"), the claims table ("Claims"), each dataset's table and
# figures (its category; dataset names longest first, since one may begin
# another), a sensitivity study's ("Sensitivity"). The wildcard a file
# matches says where it goes.
REPORT_PATTERNS = [
    "{page,report}.html",
    "tables/{table,claims}.html",
    "tables/dataset_{dataset}.html",
    f"figures/{{dataset,{dataset_names(sorted(AVAILABLE, key=len, reverse=True))}}}_{{figure}}.png",
    "figures/{figure,claim}_{claim}.png",
    "tables/sensitivity_{study}.html",
    "figures/{figure,sensitivity}_{study}.png",
]


report: "../reports/templates/snakemake_report.rst"


rule report:
    input:
        all_evaluations(),
        sensitivity_input(),
        f"{RESULTS}/mcap/summary.md",
    output:
        report(
            directory(f"{RESULTS}/report"),
            patterns=REPORT_PATTERNS,
            category=lambda wc: wc.get("dataset")
            or (
                "Sensitivity"
                if wc.get("study")
                else "Claims" if wc.get("table") or wc.get("claim") else "Report"
            ),
            subcategory=lambda wc: (
                "Figures" if wc.get("figure") else None if wc.get("page") else "Tables"
            ),
        ),
    log:
        f"{RESULTS}/logs/report.log",
    benchmark:
        f"{RESULTS}/benchmarks/report.tsv"
    conda:
        "envs/mrslam.yaml"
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
        study=lambda wc, input: " ".join(
            f"--sensitivity {p}" for p in sensitivity_input()
        )
        + (" --sensitivity-expected" if config.get("sensitivity_results") else "")
        + (
            f" --sensitivity-duration {shlex.quote(sensitivity_duration())}"
            if sensitivity_duration()
            else ""
        ),
        digests=json.dumps({k: CODE[k] for k in ("convert", "run", "evaluate")}),
    shell:
        "NUMBA_NUM_THREADS={threads} {params.cli} report --results {params.results} --comparisons {params.comparisons:q} "
        "--variants {params.variants:q} {params.study} --code {params.digests:q} --out {output} {input} 2> {log}"
