"""What the paper and the article show, in one place, for the tests to check: the figures the bundled cases must reproduce."""

SETUP2_ONSET_KPH = (200.0, 260.0)      # porpoising onset of the paper's setup #2 lies in this range
SETUP2_FREQ_HZ = (5.0, 10.0)           # at this frequency (paper: about 6 Hz)
SETUP3_DELAY_KPH = 30.0                # #3 delays the onset by at least this much
TD_VS_STABILITY_KPH = 15.0             # #2's time-domain onset within this of its stability onset (slow ramp)
TD_RAMP_LAG_KPH = 35.0                 # ... and on the 20 s ramp, where the oscillation needs time to grow
PAPER_SETUP2_ONSET_KPH = 210.0         # the paper's Figure 16
PAPER_STIFF_BUMP_ONSET_KPH = (210.0, 220.0)  # Figure 21: #2 -> #2 with the stiffer rear bump stop
