# Stage 3: metrics of each run against ground truth (evo), a chunk of seeds
# per job like the runs (rule evaluate_seeds_<first>_<last>).


for _chunk in SEED_CHUNKS:

    rule:
        name:
            f"evaluate_{chunk_label(_chunk)}"
        input:
            mcap=chunk_mcaps(_chunk),
            info=run_paths(_chunk, "run.json"),
            estimate=run_paths(_chunk, "estimate.mcap"),
            maps=run_paths(_chunk, "maps.npz"),
        # each evaluation JSON with its alignment file for viewers (world ->
        # the estimate's frame, evaluate_stage.tf_path), written together
        output:
            evaluation=[
                f"{RESULTS}/eval/{{dataset}}/{{method}}/seed{s}.json" for s in _chunk
            ],
            tf=[
                f"{RESULTS}/eval/{{dataset}}/{{method}}/seed{s}.tf.mcap"
                for s in _chunk
            ],
        log:
            chunk=f"{RESULTS}/logs/evaluate/{{dataset}}/{{method}}/{chunk_label(_chunk)}.log",
            seeds=[
                f"{RESULTS}/logs/evaluate/{{dataset}}/{{method}}/seed{s}.log"
                for s in _chunk
            ],
        benchmark:
            f"{RESULTS}/benchmarks/evaluate/{{dataset}}/{{method}}/{chunk_label(_chunk)}.tsv"
        conda:
            "envs/mrslam.yaml"
        # Requests per seed from the measured evaluations (tests/benchmarks/
        # RESULTS.md, "Cluster runs"), the time times the seeds.
        threads: 1
        resources:
            mem_mb=lambda wc, attempt: attempt * 1500,
            runtime=chunk_runtime(_chunk, lambda wc: 10),
        params:
            cli=CLI,
            code=CODE["evaluate"],
            run_dirs=lambda wc, input: " ".join(str(Path(p).parent) for p in input.info),
        shell:
            "NUMBA_NUM_THREADS={threads} {params.cli} evaluate --mcap {input.mcap} --run-dir {params.run_dirs} "
            "--out {output.evaluation} --log {log.seeds} 2> {log.chunk}"
