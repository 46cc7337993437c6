# golden output of: ptzcal fleet check fleet/manifest.csv -o fleet_report.csv --engine inprocess
# regenerate with: python -m tests.regression.regenerate --only fleet_check
exit_code: 0
stdout:
  jobs: 2
  ok: 0
  drifted: 1
  failed: 1
  skipped: 0
  seconds: 1.6626241840003786
  report: fleet_report.csv
  warnings: ['1 of 2 jobs failed: their reasons are in the report''s message column']
