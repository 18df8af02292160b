# The documentation site: `make docs` builds it strictly into site/ (broken links fail).
site_name: imitrec
site_description: Inferring what to imitate in manipulation actions with a recommender system
docs_dir: docs
site_dir: site
strict: true
theme:
  name: readthedocs
  navigation_depth: 3

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  not_found: warn

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
  - admonition

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true

nav:
  - Home: index.md
  - Files: files.md
  - Objects as they are: objects.md
  - The method: method.md
  - Command line: cli.md
  - Results: results.md
  - "Beyond the paper: robust": robust.md
  - Whole tasks: whole-tasks.md
  - Objects as they are: objects.md
  - Baselines: baselines.md
  - From your robot: recordings.md
  - From datasets: datasets.md
  - In robosuite: robosuite.md
  - The simulator: simulator.md
  - Physics and pictures: physics.md
  - Performance: performance.md
  - Bad input and code: hostile-input.md
  - Development: development.md
  - API reference:
      - Overview: api/index.md
      - The method: api/method.md
      - Whole tasks: api/task.md
      - Data and files: api/data.md
      - Baselines: api/baselines.md
      - Evaluation: api/evaluation.md
      - Recordings: api/recordings.md
      - Simulator: api/sim.md
      - Physics: api/physics.md
