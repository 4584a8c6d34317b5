# JSON Schema (in YAML) of a dataset's `dataset.yaml`.
$schema: "https://json-schema.org/draft/2020-12/schema"
title: dataset.yaml
type: object
additionalProperties: false
required: [name, format, description, citation, robots, files]
properties:
  name:
    type: string
    pattern: "^[a-z][a-z0-9_]{0,39}$"
    description: registry name; also the folder name and the MCAP file stem
  format:
    # one of the declared formats (datasets/formats/): filled in from FORMATS
    enum: []
  description: {type: string}
  citation:
    type: string
    minLength: 10
  sources:
    type: array
    items:
      type: object
      additionalProperties: false
      required: [url]
      properties:
        url: {type: string, pattern: "^https?://"}
        note: {type: string}
  robots:
    type: integer
    minimum: 1
    maximum: 64
  simulate:
    type: string
    description: scenario file beside dataset.yaml; the files are generated, not downloaded
  seed:
    type: integer
    minimum: 0
    description: >-
      base seed of the noise the conversion draws (simulated sensors, odometry
      or detections); realisation k draws from seed + k - 1. Recorded data
      without synthetic noise has no seed and one realisation.
  files:
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [path]
      properties:
        path:
          type: string
          # relative, inside the data root: no '.' or '..' segment
          pattern: "^(?!(.*/)?\\.\\.?(/|$))[A-Za-z0-9_.-]+(/[A-Za-z0-9_.-]+)*$"
        sha256: {type: string, pattern: "^[0-9a-f]{64}$"}
        url: {type: string, pattern: "^https?://"}
  protocol:
    # the keys every format reads; each format declaration adds its own
    # (datasets/formats/<format>.py, PROTOCOL)
    type: object
    additionalProperties: false
    properties:
      on_error:
        enum: [strict, skip]
