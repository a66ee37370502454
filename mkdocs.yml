# The documentation site: the pages of docs/ as its chapters, the API reference
# from the docstrings (mkdocstrings). Build: pip install -e '.[docs]' && mkdocs build --strict
site_name: gearsym
site_description: Symbolic derivation, code generation and periodic-orbit analysis of gear-train dynamics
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

nav:
  - Home: index.md
  - Models:
      - Built-in models: models.md
      - Model files: model-files.md
      - Drivetrains: drivetrains.md
  - Derivation and code:
      - Derivation: derivation.md
      - Code generation: codegen.md
      - Reviewing generated code: review.md
  - Analysis:
      - Engine: engine.md
      - Chaos tools: chaos.md
      - Stability charts and basins: charts.md
      - Gear quantities: gear-quantities.md
  - Reproduction: reproduction.md
  - Performance:
      - Measurements: performance.md
      - A GPU design: gpu.md
  - Command line: cli.md
  - Python API:
      - Guide: api.md
      - Reference: reference.md
  - Architecture: architecture.md
  - Changelog: changelog.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - toc:
      # GitHub's heading anchors, so a link like cli.md#gearsym-map-... works on the site and on GitHub alike
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
      permalink: true
  - tables
  - admonition
  - attr_list
  - md_in_html
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          options:
            docstring_style: numpy
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            heading_level: 3
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
