# Tolerances of the regression suite: |got - golden| <= max(abs, rel * |golden|).
# Lookup for a flattened key such as "intrinsics.fx" or "camera_matrix[0][2]" ("*" is the only wildcard):
# the global `ignore` patterns, then the global `default`, then the case's `default`, then the case's
# `keys` patterns (the last match wins). Keys ending in "[#]" are list lengths and must match exactly.
#
# Why these numbers: every command is deterministic given its seed, so on one machine results repeat
# bit for bit. Across machines only the floating-point summation order differs (BLAS/LAPACK builds,
# SIMD), which moves a well-conditioned closed-form result by ~1e-13 relative and an iterative
# (Levenberg-Marquardt) result by up to ~1e-9 relative. The defaults leave room for that and nothing
# more: a real change of an algorithm moves results by far more than 1e-7 relative.
default: {abs: 1.0e-9, rel: 1.0e-7}

# never compared: wall-clock times, creation stamps and the package version
ignore:
  - "*time_s*"
  - "*seconds*"
  - "*frames_per_second"  # ptzcal track's speed (a time)
  - "*.created"
  - "*provenance.ptzcal_version"
  - "*provenance.version"

cases:
  synth_sweep:
    # the pixels are printed rounded to 1e-6 px in the point files
    keys:
      "*table*": {abs: 2.0e-6, rel: 1.0e-9}

  # Iterative estimators (Levenberg-Marquardt in scipy or OpenCV) stop within their own step tolerance
  # (~1e-8 relative), so two machines can agree to ~1e-8 only. rel 1e-6 is still below 1/1000 of every
  # reported standard error in these cases (e.g. pan_deg 6 deg: 6e-6 deg against a standard error of 0.006).
  estimate: &iterative
    default: {abs: 1.0e-7, rel: 1.0e-6}
  estimate_free_skew: *iterative
  estimate_a34_zero_dlt: *iterative
  estimate_ransac: *iterative
  pan_matches_known_k: *iterative
  pan_matches_focal: *iterative
  pan_matches_full: *iterative
  pan_images_focal: *iterative
  pan_matches_result: *iterative
  model_add_zoom: *iterative  # its zoom step comes from the iterative pan_matches_result
  fleet_check: *iterative  # each job is an iterative rotation fit (the report's numbers)
  fleet_summary: *iterative
  pan_images_known_focal: *iterative
  calibrate_zhang: *iterative
  register: *iterative  # scipy least squares (its step tolerance), from solvePnPRansac's start
  synth_sweep_selfcal:
    # rendered PNGs (remap, bilinear, JPEG): mean absolute difference of the 8-bit values, as synth_pair
    keys:
      "*.mean_abs_diff": {abs: 0.5}
  selfcal:
    # Levenberg-Marquardt with the analytic Jacobian stops when the cost changes by < 1e-10 of itself; 1e-5
    # relative is still below 1/100 of every standard error it reports (focal 0.2 %, axis errors 0.01 deg)
    default: {abs: 1.0e-6, rel: 1.0e-5}
  synth_pair:
    # rendered PNGs: the mean absolute difference of the 8-bit pixel values (bilinear warps may round
    # differently on another OpenCV build; a wrong homography moves it by tens of levels)
    keys:
      "*.mean_abs_diff": {abs: 0.5}
