"""What we learn about trained agents, and the results pages it refills.

`heldout` (the zoo's policies with partners they never met), `partner_check` (issue 27's target: every study
partner at every seat against the greedy cook), `paper_eval` (the paper's figures with simulated and synthetic
partners), `fair_eval` and `fair_report` (a fair sweep's per-seed evaluations and their tables), `diagnose` (who
does what in a team), `crossplay`, `ablation`, `budget_report`, `proxy_measures`, `plot`, and `pages`, which
refills the generated blocks of the results pages.
"""
