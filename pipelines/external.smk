# The worked example of external methods (docs/external.md, "Evaluating your own SLAM
# system"): an external method with `example_of: <method>` imports that
# method's runs, which rule external_example_<name> first writes in the
# shapes an outside system leaves (pipelines/external_example.py).


for _name, _spec in EXTERNAL.items():
    if _spec.example_of is None:
        continue

    rule:
        name:
            f"external_example_{_name}"
        input:
            mcap=lambda wc: seed_mcap(wc.dataset, wc.seed),
            run=f"{RESULTS}/runs/{{dataset}}/{_spec.example_of}/seed{{seed}}/run.json",
            estimate=f"{RESULTS}/runs/{{dataset}}/{_spec.example_of}/seed{{seed}}/estimate.mcap",
            maps=f"{RESULTS}/runs/{{dataset}}/{_spec.example_of}/seed{{seed}}/maps.npz",
        output:
            directory(
                _spec.path.format(results=RESULTS, dataset="{dataset}", seed="{seed}")
            ),
        log:
            f"{RESULTS}/logs/external_example/{{dataset}}/{_name}/seed{{seed}}.log",
        benchmark:
            f"{RESULTS}/benchmarks/external_example/{{dataset}}/{_name}/seed{{seed}}.tsv"
        wildcard_constraints:
            seed=r"[1-9][0-9]*",
        conda:
            "envs/mrslam.yaml"
        threads: 1
        resources:
            mem_mb=lambda wc, attempt: attempt * 1500,
            runtime=lambda wc, attempt: attempt * 5,
        params:
            cli=CLI,
            code=CODE["external_example"],
            format="tum" if _spec.format == "tum" else "ros2",
            run_dir=lambda wc, input: str(Path(input.run).parent),
        shell:
            "{params.cli} write-external --format {params.format} --mcap {input.mcap} "
            "--run-dir {params.run_dir} --out {output} 2> {log}"


# `make export`: every configured dataset realisation as a ROS 2 bag, CARMEN
# logs and TUM ground truth, for SLAM systems outside this package
# (pipelines/export_stage.py).
rule export_realisation:
    input:
        f"{RESULTS}/mcap/{{dataset}}/r{{realisation}}.mcap",
    output:
        directory(f"{RESULTS}/export/{{dataset}}/r{{realisation}}"),
    log:
        f"{RESULTS}/logs/export/{{dataset}}/r{{realisation}}.log",
    benchmark:
        f"{RESULTS}/benchmarks/export/{{dataset}}/r{{realisation}}.tsv"
    wildcard_constraints:
        realisation=r"[1-9][0-9]*",
    conda:
        "envs/mrslam.yaml"
    threads: 1
    resources:
        mem_mb=lambda wc, attempt: attempt * 2000,
        runtime=lambda wc, attempt: attempt * 10,
    params:
        cli=CLI,
        code=CODE["export"],
        # the export writes <out>/<dataset>/r<k>/: the output two levels up
        out=lambda wc, output: str(Path(output[0]).parent.parent),
    shell:
        "{params.cli} export --mcap {input} --out {params.out} 2> {log}"


rule export_all:
    input:
        sorted(
            {
                f"{RESULTS}/export/{d}/r{ENTRIES[d].realisation_of(s)}"
                for d in AVAILABLE
                for s in CLAIM_SEEDS
            }
        ),
