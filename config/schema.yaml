$schema: "https://json-schema.org/draft/2020-12/schema"
title: squirmer-rod parameter study
description: >
  Config of the Snakemake workflow (config/README.md describes every key). Validated with
  snakemake.utils.validate, which also fills in the defaults below. `scene` is passed to the
  engine (engine/core/scene.py); its sub-keys are checked here by name, their values by the engine
  when the Snakefile is parsed, before any job runs.
type: object
additionalProperties: false
required: [study]

$defs:
  list_of_alpha:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: number, minimum: 1.0, description: "rod aspect ratio alpha = l_S / 2R"}
  list_of_phi:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: number, exclusiveMinimum: 0.0, exclusiveMaximum: 1.0, description: "2D area fraction phi"}
  list_of_chi:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: number, minimum: -1.0, maximum: 1.0, description: "pusher (< 0) / puller (> 0) strength chi"}
  list_of_variants:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9.-]*$"}
  grid_block:
    type: object
    additionalProperties: false
    minProperties: 1
    properties:
      alpha: {$ref: "#/$defs/list_of_alpha"}
      phi: {$ref: "#/$defs/list_of_phi"}
      chi: {$ref: "#/$defs/list_of_chi"}
      variant: {$ref: "#/$defs/list_of_variants"}
      seeds:
        description: "the seeds of this block's points (replaces the study's `seeds`)"
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 0}
  xyz:
    type: array
    minItems: 3
    maxItems: 3
    items: {type: number}
  resources:
    type: object
    additionalProperties: false
    properties:
      threads: {type: integer, minimum: 1, default: 1}
      mem_mb: {type: integer, minimum: 1, default: 2000}
      runtime: {type: integer, minimum: 1, default: 30, description: "minutes on attempt 1; attempt n gets n times this"}
      gpu: {type: integer, minimum: 0, default: 0}
      gpu_model: {type: string, pattern: "^[A-Za-z0-9_.:-]{0,64}$", default: "", description: "the SLURM executor's GPU model (letters, digits, _ . : -), empty: any"}
  scene:
    type: object
    additionalProperties: false
    description: "engine scene (engine/core/scene.py) without rods.aspect_ratio, rods.phi, rods.chi, run.seed (grid and seeds set them)"
    properties:
      box:
        type: object
        additionalProperties: false
        properties:
          cells:
            type: array
            minItems: 3
            maxItems: 3
            items: {type: integer, minimum: 1}
      boundaries:
        type: object
        additionalProperties: false
        properties:
          walls:
            oneOf:
              - {type: boolean}
              - type: object
                additionalProperties: false
                properties:
                  enabled: {type: boolean}
                  ghosts: {enum: [mirror, thermal]}
      fluid:
        type: object
        additionalProperties: false
        properties:
          rule: {enum: [srd, at, at_a, extended]}
          n0: {type: number, exclusiveMinimum: 0}
          kT: {type: number, exclusiveMinimum: 0}
          mass: {type: number, exclusiveMinimum: 0}
          dt: {type: number, exclusiveMinimum: 0}
          srd_angle: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 180}
          srd_thermostat: {type: boolean}
          c: {type: number, exclusiveMinimum: 0}
          probability: {enum: [bounded, linear]}
          angular_momentum: {type: boolean}
          restore_kT: {type: boolean}
          thermostat: {type: boolean}
      rods:
        type: object
        additionalProperties: false
        properties:
          n_spheres: {type: integer, minimum: 1}
          radius: {type: number, exclusiveMinimum: 0}
          B1: {type: number}
          beta: {type: number}
          epsilon: {type: number, exclusiveMinimum: 0}
          substeps: {oneOf: [{const: auto}, {type: integer, minimum: 1}]}
          confinement: {enum: [none, constraint, harmonic]}
          placement: {enum: [auto, lattice, random]}
          trajectory_every: {type: integer, minimum: 1}
      observables:
        type: object
        additionalProperties: false
        properties:
          every: {type: integer, minimum: 1}
          temperature: {type: boolean}
          momentum: {type: boolean}
          pressure: {type: boolean}
          fields: {type: boolean}
      run:
        type: object
        additionalProperties: false
        properties:
          steps: {type: integer, minimum: 1}
          equilibration: {type: integer, minimum: 0}
          device: {type: string, pattern: "^(cpu|cuda(:[0-9]+)?)$"}
          dtype: {enum: [float32, float64]}
          checkpoint_every: {type: integer, minimum: 0}
          write_every: {type: integer, minimum: 0}
          sort_every: {oneOf: [{const: auto}, {type: integer, minimum: 0}]}
          compile: {oneOf: [{type: boolean}, {const: auto}]}
          rng: {enum: [auto, torch, counter]}
          check_every: {type: integer, minimum: 0}
          max_temperature_ratio: {type: number, exclusiveMinimum: 1}
          target_error:
            description: "extend each run until the block error of an observable meets a target (docs/choose.md); the points table carries target_error.{value,error,met,steps}"
            type: object
            additionalProperties: false
            required: [observable, max_steps]
            properties:
              observable: {enum: [P, kT, eta, swim_speed, polar_order]}
              relative: {type: number, minimum: 0}
              absolute: {type: number, minimum: 0}
              max_steps: {type: integer, minimum: 1}

properties:
  study:
    type: string
    pattern: "^[A-Za-z0-9][A-Za-z0-9_-]*$"
    description: "name of the study (letters, digits, _ and -; it forms paths, so no dots or slashes): prefix of results/tables/<study>_*.{parquet,csv} and results/figures/<study>*"
  grid:
    description: "one block {alpha, phi, chi, variant: lists} (their product) or a list of blocks (union of products)"
    if: {type: array}
    then:
      type: array
      minItems: 1
      items: {$ref: "#/$defs/grid_block"}
    else: {$ref: "#/$defs/grid_block"}
  seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
    default: [1]
  variants:
    type: object
    description: "name -> scene overrides (merged into `scene`), chosen per grid point by the grid key `variant`"
    default: {}
    additionalProperties: {$ref: "#/$defs/scene"}
  scene:
    $ref: "#/$defs/scene"
    default: {}
  targets:
    type: object
    description: "physics targets for `mpcd choose` (engine.choose.TARGET_KEYS: compressibility, peclet, mach_max, radius, box_rod_lengths, slit_radii, swim_times, ...): each grid point's scene is chosen from them with its own alpha, phi, chi, then `scene` overrides any field (docs/choose.md)"
  threads_per_run:
    type: integer
    minimum: 1
    default: 1
    description: "torch threads of one simulation (mpcd run --threads)"
  segment_steps:
    type: integer
    minimum: 0
    default: 0
    description: "run each simulation as chained jobs of at most this many MPCD steps (equilibration included), each checkpointed and retried alone, so that every job fits a partition's time limit; 0 = one job per run"
  keep_checkpoints:
    type: boolean
    default: true
    description: "keep runs/.../checkpoint.pt after a run completed (false: delete it; a retry or an extension of the run then starts afresh)"
  analysis:
    type: object
    additionalProperties: false
    default: {}
    properties:
      start: {type: integer, minimum: 0, default: 0, description: "first snapshot analysed"}
      blocks: {type: integer, minimum: 1, default: 5, description: "time blocks for errors and confidence"}
      bin_width: {type: number, exclusiveMinimum: 0, default: 1.0, description: "pair-correlation bins (a0)"}
      cluster_cutoff_diameters: {type: number, exclusiveMinimum: 0, default: 1.02, description: "cluster cutoff in sphere diameters 2R"}
  plots:
    type: object
    additionalProperties: false
    default: {}
    properties:
      x: {enum: [alpha, phi, chi], default: phi}
      y: {enum: [alpha, phi, chi], default: alpha}
      run_figures: {type: boolean, default: true}
  resources:
    type: object
    additionalProperties: false
    default: {}
    properties:
      simulate: {$ref: "#/$defs/resources", default: {}}
      analyse: {$ref: "#/$defs/resources", default: {}}
  validation:
    type: object
    additionalProperties: false
    default: {}
    properties:
      cases:
        type: array
        default: []
        items:
          type: object
          additionalProperties: false
          required: [name, case, rule]
          properties:
            name: {type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"}
            case: {enum: [eos, shear, poiseuille]}
            rule: {enum: [srd, at, at_a, extended]}
            n0: {type: number, exclusiveMinimum: 0}
            dt: {type: number, exclusiveMinimum: 0}
            c: {type: number, exclusiveMinimum: 0}
            probability: {enum: [bounded, linear]}
            cells: {type: integer, minimum: 2}
            steps: {type: integer, minimum: 1}
            shear_rate: {type: number}
            g: {type: number}
            seed: {type: integer, minimum: 0}
            compressibility: {type: boolean}
