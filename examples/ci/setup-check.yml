# Setup check for a generic CI runner (GitLab CI, Woodpecker, Drone, GitHub Actions: the steps are
# plain shell). It installs ridecalc, compares the proposed setup against the base one and fails
# the job when the new setup porpoises earlier or loses downforce; the comparison CSV is kept as
# an artefact. Copy it, set BASE and NEW to your files, and adapt the few runner-specific keys.
# ridecalc is on no package index: RIDECALC names what pip installs, the wheel your team builds
# once (`pip wheel --no-deps -w wheels /path/to/ridecalc`, kept in the repository or a shared
# folder) or the team's repository of ridecalc itself ("git+https://YOUR-GIT-HOST/ridecalc.git").
name: setup-check
variables:
  RIDECALC: wheels/ridecalc-0.8.0-py3-none-any.whl
  BASE: configs/setup1_baseline.yaml
  NEW: configs/setup3_raised_5_10.yaml
steps:
  - name: install
    run: |
      python3 -m venv .venv
      . .venv/bin/activate
      pip install "$RIDECALC"
  - name: compare
    run: |
      . .venv/bin/activate
      mkdir -p artefacts
      ridecalc compare "$BASE" "$NEW" -o artefacts/compare.csv \
        --fail-if 'b.stability_onset_kph < 290' \
        --fail-if 'delta.downforce_250kph_n < -1500'
      ridecalc compare "$BASE" "$NEW" --no-time-domain
artifacts:
  paths:
    - artefacts/compare.csv
