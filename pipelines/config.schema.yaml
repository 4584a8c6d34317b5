$schema: "https://json-schema.org/draft/2020-12/schema"
title: workflow configuration
description: >-
  A configuration of the workflow (pipelines/config*.yaml or a --configfile)
  as pipelines/config_checks.py validates it when the workflow starts: after
  --config has narrowed it and its methods have been resolved from the
  catalogue pipelines/methods.yaml (docs/workflow.md, "Workflow"). Every key has a
  description (tests/test_config_files.py).
type: object
additionalProperties: false
required: [datasets, methods, seeds]
properties:
  data_root:
    description: >-
      The folder holding the real data sets (docs/datasets.md, "Data root"), relative
      to the repository or absolute; null for data/. The environment
      variable MRSLAM_DATA_ROOT overrides it.
    type: [string, "null"]
  results:
    description: >-
      The results folder every output goes under (results/, results/ci, ...);
      a run holds it alone (docs/workflow.md, "Workflow").
    type: string
    pattern: "^[A-Za-z0-9_./-]+$"
  datasets:
    description: >-
      The datasets to run, names of the registry (datasets/entries/<name>/dataset.yaml,
      `mrslam list`); real ones missing from the data root are skipped with a
      note. --config datasets=a,b replaces them.
    type: array
    minItems: 0
    uniqueItems: true
    items: {type: string, pattern: "^[a-z][a-z0-9_]{0,39}$"}
  methods:
    description: >-
      The methods to run, {name: entry} in the order of the report, as the
      workflow sees them once resolved. A configuration file names them as a
      list of names of the catalogue pipelines/methods.yaml (an item may be
      {name: entry} instead, for a method of that configuration alone, under
      a name the catalogue does not hold), or gives the mapping itself
      (pipelines/catalogue.py). --config methods=a,b chooses among them;
      a mapping given to --config is merged into them.
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[a-z][a-z0-9_]{0,39}$"}
    additionalProperties:
      description: >-
        A method: a declared method of algorithms/registry.py with its
        params, or an outside system's results (`external`); checked by
        pipelines/methods.py.
      type: object
      additionalProperties: false
      minProperties: 1
      properties:
        module:
          description: >-
            The declared method (a name in algorithms/registry.py's METHODS,
            whose adapter is algorithms/<package>/method.py).
          type: string
          pattern: "^[a-z][a-z0-9_]*$"
        params:
          description: >-
            The params the method's run() gets, checked against its
            parse_params; `per_dataset: {<dataset>: {...}}` overrides some on
            one dataset (docs/methods.md, "Methods").
          type: object
        external:
          description: >-
            Where an outside system's results are and how to read them: path,
            format, frame, topics, example_of (docs/external.md, "Evaluating your own
            SLAM system").
          type: object
  method_params:
    description: >-
      Overrides of catalogue methods' params for this configuration,
      {method: {param: value}}, laid over the catalogue entry's params (a
      nested mapping such as per_dataset key by key); the one place a
      configuration changes a method. An error in one names its key here.
    type: object
    propertyNames: {pattern: "^[a-z][a-z0-9_]{0,39}$"}
    additionalProperties:
      description: "The params of one method to override, {param: value}."
      type: object
  seeds:
    description: >-
      The seeds every run gets (seed k on data realisation k where the data
      are synthetic; docs/evaluation.md, "Report and claims"). --config seeds=1,2
      replaces them, and the claim seeds too unless claim_seeds is given.
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 1}
  claim_seeds:
    description: >-
      The seeds of the runs a claim uses (each method a claim names, on each
      dataset it applies to: reports/claims.yaml), in addition to `seeds`;
      default: `seeds`.
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 1}
  chunk_seeds:
    description: >-
      The seeds of one method on one dataset that one job runs (docs/workflow.md,
      "Chunks of seeds"; default 5); 1 gives a job per seed.
    type: integer
    minimum: 1
  sensitivity:
    description: >-
      A sensitivity study: variant datasets of a simulated one, whose runs
      measure one claim (pipelines/sensitivity.py; docs/evaluation.md, "Report and claims").
    type: object
    additionalProperties: false
    required: [claim, dataset, detector_noise, glimpse, meeting_s]
    properties:
      claim:
        description: The claim the study measures, an id of reports/claims.yaml.
        type: string
        pattern: "^[a-z0-9_]+$"
      dataset:
        description: The simulated dataset the variants are generated from.
        type: string
        pattern: "^[a-z][a-z0-9_]{0,19}$"
      detector_noise:
        description: The robot detector's range and heading noise of each variant, as multiples of the scenario's.
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, minimum: 0}
      glimpse:
        description: With (true) or without (false) the detections before `meeting_s`; a variant for each.
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: boolean}
      meeting_s:
        description: The time (s) before which a variant without the glimpse has no detections.
        type: number
        exclusiveMinimum: 0
  sensitivity_results:
    description: >-
      The results folder of a sensitivity study whose figure the report shows
      once it has been run (`make sensitivity`), or whose absence it states.
    type: string
    pattern: "^[A-Za-z0-9_./-]+$"
  measured_duration:
    description: >-
      In a study's own configuration: how long `make sensitivity` took when it
      was last measured (tests/benchmarks/RESULTS.md), which the reports that
      show the study (or say it has not been run) give beside the command.
    type: string
    maxLength: 200
  comparisons:
    description: >-
      Paired comparisons [method, method] the report makes per dataset, when
      both ran (docs/evaluation.md, "Report and claims").
    type: array
    items:
      type: array
      minItems: 2
      maxItems: 2
      items: {type: string, pattern: "^[a-z][a-z0-9_]{0,39}$"}
