"""MIRA-PRM: mission-conditioned priors, persistent adaptive roadmap, evidence-gated refinement."""
