# softsim's documentation site: `mkdocs build --strict` (tests/test_docs_build.py), `mkdocs serve`.
site_name: softsim
site_description: Soft-robot simulation with tetrahedral FEM in Taichi, and deterministic learning of motion dynamics
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    primary: teal

exclude_docs: |
  *.py

not_in_nav: |
  /results/**

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

hooks:
  - docs/tools/mkdocs_hooks.py        # generated parts: result tables from JSON, `softsim --help`

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            docstring_options:
              warn_missing_types: false     # numpy-style types are prose here: "(n, 3) array"
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_if_no_docstring: false
            filters: ["!^_"]

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Viewer: viewer.md
  - Gallery:
      - Overview: gallery/index.md
      - Cantilever: gallery/cantilever.md
      - Cube drop: gallery/cube_drop.md
      - Finger: gallery/finger.md
      - Finger and obstacle: gallery/finger_obstacle.md
      - Inchworm on the floor: gallery/inchworm_floor.md
      - Inchworm floor picture: gallery/inchworm_floor_picture.md
      - Inchworm walk: gallery/inchworm_walk.md
      - Multi-cavity beam: gallery/multi_cavity.md
      - PneuNet: gallery/pneunet.md
      - Gripper: gallery/gripper.md
      - Finger, inverse actuation: gallery/finger_inverse.md
      - Trunk, inverse actuation: gallery/trunk_inverse.md
      - Multi-cavity, inverse actuation: gallery/multi_cavity_inverse.md
      - PneuNet, inverse actuation: gallery/pneunet_inverse.md
  - Tutorials:
      - Your STL as a pneumatic finger: tutorials/stl-pneumatic-finger.md
      - A cable robot with your own gait: tutorials/cable-robot-gait.md
      - Your robot's log to path following: tutorials/log-to-path-following.md
  - Coming from SOFA: sofa.md
  - Physics and models: physics.md
  - Solvers: solvers.md
  - Contact and friction: contact.md
  - Holding a body: constraints.md
  - Several bodies: multibody.md
  - Inverse actuation: inverse.md
  - Calibration: calibration.md
  - The experiment: experiment.md
  - The turns explained: turns.md
  - Floor robot convergence: floor_convergence.md
  - Command line and file formats: cli.md
  - Output files: outputs.md
  - Benchmarks: benchmarks.md
  - Recipes:
      - A term: recipes/term.md
      - An actuator: recipes/actuator.md
      - A step strategy: recipes/step_strategy.md
      - A robot: recipes/robot.md
  - Developing softsim: development.md
  - API reference:
      - softsim: api/softsim.md
      - Meshes: api/mesh.md
      - Bodies, materials, scenes: api/scene.md
      - Actuators, constraints, forces: api/actuators.md
      - Contact: api/contact.md
      - Solvers: api/solver.md
      - Output and pictures: api/io.md
      - The inchworm and robots: api/apps.md
      - learning estimators: api/learning.md
