# The documentation site: `make docs` (mkdocs build --strict -d site); tests/test_docs.py builds
# it the same way. Pages live in docs/; the README is the repository's front page.
site_name: slung
site_description: Plan, simulate and analyse missions of a quadrotor carrying a slung load
docs_dir: docs
strict: true
validation:            # with strict, each of these fails the build
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
nav:
  - Home: index.md
  - Commands: commands.md
  - Mission files: missions.md
  - Models: models.md
  - Errata of the paper: errata.md
  - Sources for the real flight: realism.md
  - Metrics: metrics.md
  - Input shaping: shaping.md
  - Delivery: delivery.md
  - The log: log.md
  - Python API: api.md
  - Performance: performance.md
  - Code layout: layout.md
