# golden output of: ptzcal predict 600 400 --intrinsics camera.yaml --from 0 0 --to 10 -5
# regenerate with: python -m tests.regression.regenerate --only predict
exit_code: 0
stdout: {u_from: 600.0, v_from: 400.0, u_to: 420.7911409887283, v_to: 309.87715013774596, in_front: true, in_view: true}
