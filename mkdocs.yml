site_name: mecanum-jax
site_description: Differentiable, batched JAX dynamics of a four-wheeled mecanum robot (Hendzel & Rykała 2017), with parameter identification and kinematic calibration from robot logs.
docs_dir: docs
site_dir: site
strict: true
validation:
  anchors: warn   # a link to a missing #anchor fails the strict build
exclude_docs: |
  hooks/
  tools/
use_directory_urls: false  # site/ opens from the file system too (file:///.../site/index.html)

theme:
  name: material
  font: false        # no web fonts from another host: the system's fonts
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      primary: indigo
      toggle: {icon: material/brightness-4, name: Light mode}

extra_css:
  - stylesheets/extra.css

hooks:
  - docs/hooks/cli_reference.py   # docs/cli.md: the reference generated from the argparse parsers
  - docs/hooks/maths.py           # $...$ and $$...$$ rendered to MathML at build time (no script)

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight:
      anchor_linenums: false
  - pymdownx.inlinehilite
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
  - pymdownx.superfences

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          inventories: []
          options:
            docstring_style: google
            docstring_options:
              warn_missing_types: false  # signatures carry the types; see docs/contributing.md
            docstring_section_style: list
            show_root_heading: true
            show_root_full_path: true
            show_root_members_full_path: false
            show_object_full_path: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            show_source: false
            merge_init_into_class: true
            members_order: source
            filters: public
            extensions:
              - griffe_public_redundant_aliases
              - docs/hooks/griffe_pytree.py:PytreeDataclasses  # __init__ of @pytree dataclasses, NamedTuples
              - docs/hooks/griffe_signatures.py:PublicSignatures  # values, not private helpers, in signatures
              - docs/hooks/griffe_attributes.py:AttributesInTable  # fields once, in the Attributes table
            show_submodules: false
            summary:  # tables of members; not of submodules (internal, cli are not API)
              attributes: true
              functions: true
              classes: true
              modules: false
            show_if_no_docstring: true
            heading_level: 2  # one object per directive under the page's title (docs/api/*.md)

nav:
  - Getting started: index.md
  - Tutorial: tutorial.md
  - Guides:
      - The model: model.md
      - Logs: logs.md
      - On your own robot: own-robot.md
      - Identify A, B, C, f: identify.md
      - Design an experiment: experiment-design.md
      - Validate a fit: validate.md
      - Calibrate a real robot: calibrate.md
      - Calibration on messy motion capture: calibrate-faults.md
      - Use the identified robot: export.md
      - Monte Carlo studies: montecarlo.md
      - In your own JAX code: jax.md
      - Performance: performance.md
      - Shape buckets: shape-buckets.md
  - Reference:
      - Command line: cli.md
      - mecanum_jax:
          - Parameters, errors, types: api/mecanum_jax.md
          - Models: api/models.md
          - Dynamics: api/dynamics.md
          - Kinematics: api/kinematics.md
          - Simulation and integrators: api/simulation.md
          - Trajectories: api/trajectories.md
      - mecanum_jax.logs:
          - Reading logs: api/logs.md
          - Writing logs: api/logs-writing.md
          - Simulated logs and sensors: api/logs-sensors.md
      - mecanum_jax.montecarlo:
          - Batched rollouts: api/montecarlo.md
          - Monte Carlo studies: api/montecarlo-studies.md
          - Controllers and paths: api/montecarlo-control.md
      - mecanum_jax.testing: api/testing.md
      - identification:
          - The fit and its result: api/identification.md
          - Validation: api/validation.md
          - Calibration: api/calibration.md
          - Experiment design: api/design.md
          - Structure search and synthetic logs: api/structure.md
      - identification.export: api/export.md
  - Glossary: glossary.md
  - Contributing: contributing.md
  - Changelog: changelog.md
