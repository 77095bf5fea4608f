"""One mission as the protocol measures it: plan under the timer, then the A* reference and
independent validation outside it (`mission`, `reference`).

Imports the planners, the validator and `mira.campaign.spec` (protocol constants).
"""
