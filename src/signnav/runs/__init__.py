"""Runs: one agent through one episode (:mod:`.rollout`), and a map over many episodes in parallel, in local
processes or on a Ray cluster (:mod:`.parallel`); shared by evaluation and by training's rollouts."""
