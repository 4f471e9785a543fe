"""The trainers, the rollout loop and partner pools they share, and the export of a run as a policy directory.

`ppo` and `loop` are the update and the training loop; `rollout.play` is the one rollout every trainer and data
collector runs; `partners` holds the partner pools a best response plays with. Trainers with a command line:
`mappo` (self-play and population pools, with MEP's, HSP's and the influence terms), `best_response` (FCP, MEP,
GAMMA, PPO_BC and IBTS's teachers), `gamma` (the VAE), `predictor` (IBTS's trajectory predictor), `distill`
(IBTS's student) and `bc` (behaviour cloning of human play); `export` turns a run into a policy directory.
"""
