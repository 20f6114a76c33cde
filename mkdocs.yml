# The docs site: `pip install -e ".[docs]" && mkdocs build --strict` writes site/;
# `mkdocs serve` shows it at http://127.0.0.1:8000 while editing.
site_name: tirering
site_description: Flexible-rigid ring tire model — spindle force variation from tire non-uniformity
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  identify_example.py
nav:
  - Home: index.md
  - Model: model.md
  - Out of plane (lateral): lateral.md
  - The paper, claim by claim: paper.md
  - Your own tire: tire.md
  - Identification and forecast: identify.md
  - Monte-Carlo studies: montecarlo.md
  - Architecture: architecture.md
  - Performance: performance.md
  - API reference: api.md
theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: true
            heading_level: 2
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
