# The docs site: `make docs` builds it into build/site with `mkdocs build --strict` (every
# warning is an error); tests/test_docs_site.py builds it in `make test`. The pages are the
# Markdown in docs/, readable on GitHub as they are; the behaviour catalogue
# (reference/nodes.md) is written from the node registry at build time by
# docs/hooks/node_catalogue.py, and the API reference from the docstrings by mkdocstrings.
site_name: bt_probe
site_description: Probe-before-step walking for legged robots on terrain that may collapse
site_url: https://bt-probe.github.io/bt_probe/
repo_url: https://github.com/bt-probe/bt_probe
repo_name: bt-probe/bt_probe
edit_uri: edit/main/docs/
docs_dir: docs
site_dir: build/site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - toc.follow
    - search.highlight
    - search.suggest
    - content.code.copy

# Not pages: the hooks' own code, and the classifier's table fragments (each is inside the
# evaluation page beside it, which is in the nav).
exclude_docs: |
  hooks/
  __pycache__/
not_in_nav: |
  classifier/*/leave_one_material_out.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.inlinehilite

hooks:
  - docs/hooks/node_catalogue.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # behaviours/, backends/, trees/ read as bt_probe.behaviours, ... (package-dir)
            extensions:
              - docs/hooks/griffe_package_dirs.py:SetuptoolsPackageDirs
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            heading_level: 3
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            filters: ["!^_"]

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guides:
      - Tree files (BT.CPP v4 XML): xml-trees.md
      - From Python: python-api.md
      - Testing your own behaviours: testing-behaviours.md
      - Seeing a walk: seeing-a-walk.md
      - What a run directory holds: run-record.md
      - Running on the robot: running-on-the-robot.md
      - Inside a ROS 2 node: ros2.md
      - Random terrain and campaigns: campaigns.md
  - How it works:
      - Architecture: architecture.md
      - Posing: posing.md
      - Region-aware probing: region-probing.md
      - The collapse classifier: classifier.md
      - "Classifier report: PyBullet probes": classifier/pybullet/evaluation.md
      - "Classifier report: kinematic probes": classifier/kinematic/evaluation.md
  - Experiments:
      - "A: collapsible terrain": experiments/A.md
      - "A, start jittered": experiments/A-jitter.md
      - "B: walk by walk": experiments/B.md
      - "C: gait and stance": experiments/C.md
      - Random terrain: experiments/random.md
  - Reference:
      - Behaviour catalogue: reference/nodes.md
      - Python API: reference/api.md
      - Test kit: reference/testing.md
      - ProbeStep's pieces: reference/probing.md
