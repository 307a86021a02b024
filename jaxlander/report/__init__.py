"""The paper's science over the sweeps' outputs: results/REPORT.md.

  claims        each paper claim as one record: its measure, our value, verdict and reason
  verdicts      the claim record and its verdict vocabulary and rules
  paper_values  the paper's own figures the claims are judged against
  measures      the paper's training measures (best block, best rolling mean, divergence)
  reasons       why a claim missed, measured from the cells' own files
  generalist    sweep robust's section: the generalist beside the specialists and the controller
  paper_report  results/REPORT.md: the claims rendered beside the force table, runs and figures

Reads the sweeps' outputs through jaxlander.sweep.results (summary.csv as typed rows). May import
jaxlander.sweep, jaxlander.analysis, jaxlander.train, jaxlander.env and the shared top-level
modules. Never bench or cli.
"""
