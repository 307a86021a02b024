"""The uncertainty study (noise, belief agents, failure, forces): `study` evaluates agents under
conditions and caches the results; `study_figures` draws them;
`python -m jaxlander.analysis.uncertainty` runs both.

May import: jaxlander.train, jaxlander.agents, jaxlander.env, jaxlander.analysis and the shared
top-level modules.
"""
