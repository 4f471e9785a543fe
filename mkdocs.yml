# The documentation site: `make docs` builds it into site/ with --strict (CI does too), `make docs-serve` serves it.
site_name: ibts
site_description: Zero-shot human-AI teaming research in Overcooked, the IBTS paper and its human study
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
  palette:
    - scheme: default
      toggle: {icon: material/weather-night, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/weather-sunny, name: Light mode}
markdown_extensions:
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options: {show_source: false, show_root_heading: true, heading_level: 2, members_order: source,
                    docstring_style: google, show_if_no_docstring: false, filters: ["!^_"]}
validation:
  omitted_files: info  # result folders under docs/ hold pages that no navigation lists
  links:
    # a page may link a file of the repository outside docs/ (a result, a figure); tests/test_docs.py checks
    # that every relative link of every page resolves
    not_found: info
    anchors: warn
nav:
  - Home: index.md
  - Tutorials:
      - Run a study: tutorials/run-a-study.md
      - Train an agent: tutorials/train-an-agent.md
      - Add a method: tutorials/add-a-method.md
      - Load the dataset: tutorials/load-the-dataset.md
  - How-to guides:
      - Deploy the server: deployment.md
      - PostgreSQL: howto/postgresql.md
      - Recruit on Prolific: howto/prolific.md
      - LLM partners: howto/llm-partners.md
      - Human data: human-data.md
      - Security: security.md
  - Reference:
      - The engine: engine.md
      - Engine rules: engine-rules.md
      - Agents: agents.md
      - Training: training.md
      - The method registry: methods.md
      - Experiments as data: experiments.md
      - IBTS: ibts.md
      - Teamwork measures: measures.md
      - Evaluation: evaluation.md
      - Readings of the paper: paper-readings.md
      - The server: server.md
      - The study platform: study.md
      - The study pages: study-pages.md
      - Protocol: protocol.md
      - The release format: release.md
      - The dataset: dataset.md
      - Analysis: analysis.md
      - API:
          - overcooked: api/overcooked.md
          - agents: api/agents.md
          - training: api/training.md
          - study: api/study.md
          - server: api/server.md
  - Results:
      - The partner check: results/partner-check.md
      - The fair comparison: results/fair.md
      - Held-out evaluation of the zoo: results/zoo.md
      - The paper's Figures 3 and 4: results/paper-evaluations.md
      - Are our best responses good partners?: partners.md
      - Training speed: speed.md
