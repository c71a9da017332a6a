site_name: IRB 120 vision-guidance twin
site_description: A digital-twin testbench of a vision-guided ABB IRB 120 — rendered stereo webcams, the thesis's vision, an emulated IRC5 that runs RAPID on Linux.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen_reference.py
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            show_root_heading: true
            heading_level: 2
            docstring_style: google
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Tutorials:
      - First run: tutorials/first-run.md
      - The viewer: tutorials/viewer.md
      - Tune the filter constants: tutorials/tuning.md
      - A pose target: tutorials/pose-target.md
  - How-to guides:
      - Take it to the cell: how-to/cell.md
      - Run a system folder: how-to/system-folder.md
      - Load, check and run RAPID: how-to/rapid.md
      - EGM and RWS clients: how-to/egm-rws.md
      - Calibrate cameras: how-to/calibrate.md
      - Choose the rig: how-to/geometry.md
      - Run other people's code safely: how-to/untrusted.md
      - Install it as a package: how-to/package.md
      - Add a RAPID instruction: how-to/add-rapid-instruction.md
      - Add a vision preset: how-to/add-preset.md
      - Add a transport: how-to/add-transport.md
  - Reference:
      - Command line: reference/cli.md
      - Vision presets: reference/presets.md
      - RAPID coverage: reference/rapid.md
      - Transports: reference/transports.md
      - metrics.json: reference/metrics.md
      - The seams' APIs: reference/api.md
      - Benchmarks: reference/benchmarks.md
  - Explanation:
      - The house: explanation/house.md
      - Two clocks: explanation/clocks.md
      - Fidelity and determinism: explanation/fidelity.md
      - Where a frame's time goes: explanation/latency.md
      - The emulated IRC5: explanation/controller.md
