site_name: lyapunov-arm
site_description: Lyapunov acceleration control of a planar arm, tested on MuJoCo rigid-body physics
docs_dir: docs
site_dir: site
# Strict builds (`make test`) turn every warning below into an error.
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    scheme: default

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scenario files and models: scenarios.md
  - Command line: cli.md
  - Method and the paper's slips: method.md
  - Results: results.md
  - Obstacles: obstacles.md
  - Videos and the viewers: videos.md
  - Performance: performance.md
  - Sizing the next scale: sizing.md
  - Write your own law: write-your-own-law.md
  - Development: development.md
  - API reference: api.md

# The figures and videos stay in renders/ (one copy in git); the hook puts them into the
# site and turns the pages' links to them, one folder up as in a clone, into site links.
hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:  # a page quotes a file of the repository as it is
      base_path: [.]
      check_paths: true
  - pymdownx.highlight
