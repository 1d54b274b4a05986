"""Runs of a scenario: its configuration, the closed loop in process (sim) and over a bus (hil), campaigns,
comparisons, tuning, reports and the files a run writes."""
