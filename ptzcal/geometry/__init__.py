"""Pure geometry: functions on numpy arrays, no files, no click, no printing."""
