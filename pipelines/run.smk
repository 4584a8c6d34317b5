# Stage 2: every method on every dataset with every seed, a chunk of seeds
# per job (pipelines/chunk.py): rule run_seeds_<first>_<last> writes the
# same per-seed folders a job per seed would.


wildcard_constraints:
    method=r"[a-z][a-z0-9_]{0,39}",


for _chunk in SEED_CHUNKS:

    rule:
        name:
            f"run_{chunk_label(_chunk)}"
        input:
            mcap=chunk_mcaps(_chunk),
            external=external_inputs(_chunk),
        output:
            estimate=run_paths(_chunk, "estimate.mcap"),
            maps=run_paths(_chunk, "maps.npz"),
            info=run_paths(_chunk, "run.json"),
        log:
            chunk=f"{RESULTS}/logs/run/{{dataset}}/{{method}}/{chunk_label(_chunk)}.log",
            seeds=[
                f"{RESULTS}/logs/run/{{dataset}}/{{method}}/seed{s}.log"
                for s in _chunk
            ],
        benchmark:
            f"{RESULTS}/benchmarks/run/{{dataset}}/{{method}}/{chunk_label(_chunk)}.tsv"
        conda:
            "envs/mrslam.yaml"
        # Requests per seed from the measured runs (tests/benchmarks/RESULTS.md,
        # "Cluster runs"), times the seeds of the chunk for the time; memory is
        # one seed's, since the seeds run one after the other. One core: numba
        # gets as many threads as the rule declares (NUMBA_NUM_THREADS), since
        # more threads than cores spin, and the spinning counts as the CPU time
        # the timing claims use.
        threads: 1
        resources:
            mem_mb=lambda wc, attempt: attempt * (1500 + 60 * particles(wc)),
            runtime=chunk_runtime(_chunk, lambda wc: 15 + particles(wc) // 2),
        params:
            cli=CLI,
            code=CODE["run"],
            method_config=lambda wc: method_config_json(wc.method),
            seeds=" ".join(map(str, _chunk)),
            out_dirs=lambda wc, output: " ".join(
                str(Path(p).parent) for p in output.info
            ),
        shell:
            "NUMBA_NUM_THREADS={threads} {params.cli} run --method {wildcards.method} "
            "--method-config {params.method_config:q} --seed {params.seeds} --mcap {input.mcap} "
            "--out-dir {params.out_dirs} --log {log.seeds} 2> {log.chunk}"
