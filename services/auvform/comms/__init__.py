"""The acoustic channel: parameters, TDMA, per-receiver modem simulation and the lockstep lookahead.

Pure code (no I/O): `params` (the mission's `channel:` section and presets), `tdma` (slot arithmetic),
`loss` (per-link random streams and loss processes), `modem` (what one agent runs), `lookahead`
(how far lockstep agents may run between synchronisations) and `timebase` (the shared time rule).
"""
