"""trailsim_analysis: charts, tables, heat-map previews and the HTML report of
trailsim's JSON statistics, and the main job that produces them.

Everything here reads the JSON that the ``trailsim`` subcommands print with
``--json`` (DESIGN.md: "JSON stats -> analysis"); nothing parses their text
output or logs (STYLE.md item 15).
"""

__version__ = "0.1.0"
