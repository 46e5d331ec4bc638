# The documentation site: `pip install ".[docs]" && mkdocs build --strict` (warnings are errors:
# a broken link, a page missing from the nav, an unresolved reference fail the build).
site_name: amb-cosim
site_description: FMI co-simulation of active-magnetic-bearing rotor systems
docs_dir: docs
strict: true
exclude_docs: |
  generate_reference.py
  generate_figures.py
  generated/*.txt
  generated/design.py
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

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
  - pymdownx.snippets:
      base_path: [docs]
      check_paths: true
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source

nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - How-to guides:
      - Bring your own machine: howto/own-machine.md
      - A rotor from a shaft drawing: howto/rotor-fem.md
      - Your own controller: howto/controller.md
      - Swap an FMU: howto/swap.md
      - Use our FMUs in other tools: howto/other-tools.md
      - The MBC500 with LMI control: howto/mbc500.md
      - Robust-control studies: howto/robust-control-studies.md
      - Measure the sensitivity: howto/sensitivity.md
      - Sweeps on Dask: howto/sweeps.md
      - Tune a controller: howto/tune.md
      - Watch a run live: howto/live-view.md
      - Recover a killed run: howto/recover.md
      - The Python API: howto/python-api.md
      - Run the tests: howto/tests.md
  - Reference:
      - Commands: reference/cli.md
      - Run files: reference/run-file.md
      - Run-file keys: reference/run-file-keys.md
      - Sweep-file keys: reference/sweep-file-keys.md
      - Tune-file keys: reference/tune-file-keys.md
      - machine.toml keys: reference/machine-file-keys.md
      - Shaft-file keys: reference/shaft-file-keys.md
      - Port contract: reference/ports.md
      - FMU variables: reference/fmu-variables.md
      - Python API: reference/api.md
  - Explanation:
      - Architecture: explanation/architecture.md
      - How a run behaves: explanation/runs.md
      - The models: explanation/models.md
      - The actuator: explanation/actuator.md
      - Loop analysis: explanation/loop-analysis.md
      - Saturation: explanation/saturation.md
      - Unbalance: explanation/unbalance.md
      - Validation against the literature: explanation/validation.md
      - How the numbers are checked: explanation/checks.md
      - Reliability: explanation/reliability.md
      - Security: explanation/security.md
      - Speed: explanation/speed.md
