# The documentation site: `make docs` builds it with warnings as errors (`make test` too).
site_name: CrowdNav-v0 + SeqGAIL
site_description: Learning robot path planning in crowds from demonstrations.
docs_dir: docs
site_dir: site
# A run's notes.md is the source of its generated results page (crowdnav results-page).
exclude_docs: |
  benchmark/*/notes.md
strict: true
theme:
  name: mkdocs
# Every link and anchor is checked; a broken one fails the build.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
  - admonition
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            # The `:param:` lines of NamedTuples and dataclasses document fields, which griffe
            # looks for in a signature and warns about; links and anchors stay strict.
            docstring_options:
              warnings: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_submodules: false
            heading_level: 2
nav:
  - Home: index.md
  - User guide:
      - The environment: environment.md
      - The RRT* expert: expert.md
      - Demonstration datasets: datasets.md
      - The FCN authors' networks: upo.md
      - SeqGAIL: seqgail.md
      - The other learners: learners.md
      - Richer observations: observations.md
      - The planner: planner.md
      - The safety layer: safety.md
      - Saving and loading: saving.md
      - The benchmark: benchmark.md
      - Metrics: metrics.md
      - Performance: performance.md
      - The batched vector env: vector_env.md
      - Reproducibility: reproducibility.md
      - On a cluster: cluster.md
      - highway-env: highway.md
      - Development: development.md
  - The method: method.md
  - Results:
      - results/index.md
      - 2026-12-24-full-plan-rrt-1200: results/2026-12-24-full-plan-rrt-1200.md
      - 2026-12-24-full-preset: results/2026-12-24-full-preset.md
      - 2026-12-24-full-fcn-rrtstar: results/2026-12-24-full-fcn-rrtstar.md
      - 2026-12-24-full-planner: results/2026-12-24-full-planner.md
      - 2026-12-24-planner-rrt: results/2026-12-24-planner-rrt.md
      - 2026-12-23-planner: results/2026-12-23-planner.md
      - 2026-12-20 full run: results/2026-12-20-full.md
      - 2026-12-20 room, seed 0: results/2026-12-20-room-seed0.md
      - 2026-12-20 highway-env: results/2026-12-20-highway.md
      - 2026-12-16 full run: results/2026-12-16-full.md
      - 2026-12-16 on 300 test scenarios: results/2026-12-16-test300.md
      - What the adversarial reward credits: results/adversarial-reward.md
      - Learning curve: results/learning-curve.md
      - A sweep with Ray Tune: results/2026-12-16-sweep.md
      - Run reports:
          - 2026-12-24-full-plan-rrt-1200: benchmark/2026-12-24-full-plan-rrt-1200/report.md
          - 2026-12-24-full-preset: benchmark/2026-12-24-full-preset/report.md
          - 2026-12-24-full-fcn-rrtstar: benchmark/2026-12-24-full-fcn-rrtstar/report.md
          - 2026-12-24-full-planner: benchmark/2026-12-24-full-planner/report.md
          - 2026-12-24-planner-rrt: benchmark/2026-12-24-planner-rrt/report.md
          - 2026-12-23-planner: benchmark/2026-12-23-planner/report.md
          - 2026-12-20 full run: benchmark/report.md
          - 2026-12-16 full run: benchmark/2026-12-16/report.md
          - 2026-12-16 on 300 test scenarios: benchmark/test300/report.md
          - Candidate slots: benchmark/slots/report.md
          - Behind the layer, 200 demonstrations: benchmark/shield/report.md
          - highway-env: benchmark/highway/report.md
          - UPO scans, upo-human: benchmark/upo/upo-human/report.md
          - UPO scans, upo-rrt: benchmark/upo/upo-rrt/report.md
          - UPO scans, upo-rrt with IRL: benchmark/upo/upo-rrt-irl/report.md
          - UPO scans, upo-human FCN-RRT*: benchmark/upo/upo-human-fcn-rrtstar/report.md
          - UPO scans, upo-human our FCN: benchmark/upo/upo-human-fcn-ours/report.md
          - UPO scans, upo-human +plan-rrt at 1,200 samples: benchmark/upo/upo-human-plan-rrt-1200/report.md
          - UPO scans, upo-human with the candidate slots: benchmark/upo/upo-human-slots/report.md
  - API reference:
      - The environment: api/env.md
      - The expert and planning: api/planning.md
      - Datasets: api/datasets.md
      - The learners: api/learners.md
      - The planner: api/planner.md
      - highway-env: api/highway.md
