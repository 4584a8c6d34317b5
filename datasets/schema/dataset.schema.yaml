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
    enum: [carmen, mrclam, dpslam, rosbag_vicon]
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
    type: object
    additionalProperties: false
    properties:
      time_rate_hz:
        type: number
        exclusiveMinimum: 0
        description: dpslam only; the rate at which timestamps are synthesised
      on_error:
        enum: [strict, skip]
      scan_times:
        enum: [log, repair, synthesize]
        description: >-
          carmen splits: use the logged scan times as they are (an error if
          they do not increase), repair the ones that do not increase by
          interpolating between neighbours, or synthesise them at
          scan_rate_hz (for logs whose stamps are unusable)
      scan_rate_hz:
        type: number
        exclusiveMinimum: 0
      laser:
        type: object
        additionalProperties: false
        properties:
          angle_min_deg: {type: number}
          fov_deg: {type: number, exclusiveMinimum: 0, maximum: 360}
          range_max: {type: number, exclusiveMinimum: 0}
      split:
        type: object
        additionalProperties: false
        required: [segments]
        properties:
          segments: {type: integer, minimum: 2, maximum: 16}
          boundaries:
            type: array
            items: {type: number, minimum: 0, maximum: 1}
          concurrent: {type: boolean}
      odometry:
        type: object
        additionalProperties: false
        properties:
          source: {enum: [recorded, simulated]}
          noise:
            type: object
            additionalProperties: false
            properties:
              a1: {type: number, minimum: 0}
              a2: {type: number, minimum: 0}
              a3: {type: number, minimum: 0}
              a4: {type: number, minimum: 0}
              min_trans: {type: number, minimum: 0}
      detections:
        type: object
        additionalProperties: false
        properties:
          enabled: {type: boolean}
          max_range: {type: number, exclusiveMinimum: 0}
          range_sigma: {type: number, minimum: 0}
          bearing_sigma: {type: number, minimum: 0}
          heading_sigma: {type: number, minimum: 0}
          clearance: {type: number, minimum: 0}
