# golden output of: ptzcal fleet summary fleet_report.csv --threshold 0.2
# regenerate with: python -m tests.regression.regenerate --only fleet_summary
exit_code: 0
stdout:
  cameras:
  - {camera: cam001, presets: 1, ok: 0, drifted: 0, failed: 1, max_drift_deg: null, worst_preset: null}
  - {camera: cam002, presets: 1, ok: 0, drifted: 1, failed: 0, max_drift_deg: 0.620831705246231, worst_preset: '1'}
