"""Baselines of the paper's tables that learn a control policy (PPO, paper section 4.2)."""
