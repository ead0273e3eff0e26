# The documentation site of snake-rs (MkDocs). Build it with
#
#   scripts/build-docs.sh            # -> target/docs-site/index.html
#
# The pages are not copied into a second place: scripts/build-docs.sh
# stages them into target/docs-src/ from where they live (docs/*.md, the
# sections of README.md on the CLI and the scenario keys, the Python and JS
# READMEs, CHANGELOG.md; packages/release-tools/stage_docs.py), with their
# links rewritten for the site; the table of contents is `nav` below. Links are checked twice: by MkDocs
# (strict: a broken link or anchor fails the build) and, on the built
# HTML, by packages/release-tools/check_links.py.
site_name: snake-rs
site_description: Simulator of the planar wheel-less snake robot of Baysal & Altas (2020)
docs_dir: target/docs-src
site_dir: target/docs-site
strict: true
use_directory_urls: false

theme:
  name: material
  font: false           # no web fonts: the site works offline
  features:
    - navigation.sections
    - content.code.copy

markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # The package's own docstrings, read from its stubs (the
          # compiled module repeats them), without building it.
          paths: [crates/snake-py/python]
          options:
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            docstring_style: sphinx
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            filters: ["!^_"]

validation:
  omitted_files: info     # a new docs/*.md not yet in nav (stage_docs.py warns)
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Getting started: index.md
  - The model:
      - Equations: model.md
      - Extensions beyond the paper: extensions.md
  - Scenario keys: scenario-keys.md
  - Command line: cli.md
  - Python API:
      - Reference: python.md
      - "Scaling out: Dask and Ray": scaling.md
      - "Optimisation from Python": optimization-python.md
      - "Reinforcement learning (Gymnasium)": rl.md
  - JavaScript API:
      - Install and use: javascript.md
      - Reference: javascript-reference.md
  - Architecture: architecture.md
  - Performance: performance.md
  - Gait optimisation: optimization.md
  - Fitting to measured data: fitting.md
  - Reproduction: reproduction.md
  - Changelog: changelog.md
