$schema: "https://json-schema.org/draft/2020-12/schema"
title: workflow configuration
type: object
additionalProperties: false
required: [datasets, methods, seeds]
properties:
  data_root: {type: [string, "null"]}
  results: {type: string, pattern: "^[A-Za-z0-9_./-]+$"}
  datasets:
    type: array
    minItems: 0
    uniqueItems: true
    items: {type: string, pattern: "^[a-z][a-z0-9_]{0,39}$"}
  methods:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[a-z][a-z0-9_]{0,39}$"}
    # a method: a module of algorithms/ with its params, or an outside
    # system's results (`external`, checked by pipelines/methods.py)
    additionalProperties:
      type: object
      additionalProperties: false
      minProperties: 1
      properties:
        module: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
        params: {type: object}
        external: {type: object}
  seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 1}
  # seeds of the runs a claim uses (each method a claim names, on each
  # dataset it applies to: reports/claims.yaml); default: `seeds`
  claim_seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 1}
  # seeds of one method on one dataset that one job runs (README, "Chunks
  # of seeds"); 1 gives a job per seed
  chunk_seeds: {type: integer, minimum: 1}
  # variant datasets of a sensitivity study (pipelines/sensitivity.py)
  sensitivity:
    type: object
    additionalProperties: false
    required: [claim, dataset, detector_noise, glimpse, meeting_s]
    properties:
      claim: {type: string, pattern: "^[a-z0-9_]+$"}
      dataset: {type: string, pattern: "^[a-z][a-z0-9_]{0,19}$"}
      detector_noise: {type: array, minItems: 1, uniqueItems: true, items: {type: number, minimum: 0}}
      glimpse: {type: array, minItems: 1, uniqueItems: true, items: {type: boolean}}
      meeting_s: {type: number, exclusiveMinimum: 0}
  # the results folder of a sensitivity study whose figure the report shows
  # (when it has been run: `make sensitivity`)
  sensitivity_results: {type: string, pattern: "^[A-Za-z0-9_./-]+$"}
  # in a study's own configuration: how long `make sensitivity` took when it
  # was last measured (tests/benchmarks/RESULTS.md), which the reports that
  # show the study (or say it has not been run) give beside the command
  measured_duration: {type: string, maxLength: 200}
  comparisons:
    type: array
    items:
      type: array
      minItems: 2
      maxItems: 2
      items: {type: string, pattern: "^[a-z][a-z0-9_]{0,39}$"}
