"""The study's numbers and claims that the reproduction report sets beside ours (theory.md,
section 10).  Numbers where the paper gives numbers; for what it gives only as a figure or a
sentence, the claim in words, which the report quotes and answers."""
from __future__ import annotations

#: Table 1: counts of one granule (the study's generator); the uncoated count is not given
TABLE1 = {"HF-A": {"particles": 2141, "bonds": 8685}, "LF": {"particles": 484, "bonds": 3180},
          "uncoated": {"particles": None, "bonds": None}}

#: the averaged experimental SPT curves' crushing points (force [N], displacement [m])
EXPERIMENT_CRUSH = {"coated": (11.18, 0.294e-3), "uncoated": (14.81, 0.356e-3)}

#: Fig. 6: the parameters the study's one-at-a-time ×/÷10 analysis found sensitive (crushing
#: force or displacement changed by ≥ 5 %), of 28 (HF) and 14 (LF); names as calibration.space's
FIG6_SENSITIVE = {"HF": ("mu_coating_coating", "mu_coating_steel", "mu_poraver_coating", "E_coating", "E_poraver",
                         "eb_poraver_coating_coating", "eb_poraver_poraver"),
                  "LF": ("E_poraver", "eb_poraver_poraver")}
FIG6_COUNT = {"HF": 28, "LF": 14}
FIG6_FACTOR, FIG6_THRESHOLD = 10.0, 0.05

#: the study's SPT and MPT settings
SPT_VELOCITY = 0.01            # m/s
SPT_DT = 5e-8                  # s (coated)
MPT_VELOCITY = 0.1             # m/s
MPT_TRAVEL = 11e-3             # m

#: claims the report answers
CLAIMS = {
    "fig7": "the calibrated models' SPT curves follow the averaged experimental curve up to its crushing point",
    "mpt_overlap": "the relative overlap (mean overlap / 0.25 mm) should stay within the 2–4 % that Hertz–Mindlin "
                   "contacts are valid for",
    "mpt_strains": "the MPT variants were compressed to 70 % strain (LF with E × 0.1 included); the softened "
                   "uncoated model until its particles left the cylinder at ~42 %",
    "fig6": "seven of the HF model's 28 parameters are sensitive (the three sliding frictions, both Young's moduli, "
            "both breakage strains), two of the LF model's 14 (Young's modulus, breakage strain)",
    "lf_curve": "the LF model at its calibrated set crushes at about 13 N at ~0.3 mm, with a numerical stiffness "
                "below the experiment's (~38 kN/m)",
    "cost": "LF ran 1.4× faster than HF in the SPT and 3.3× in the MPT (RTX 3090)",
}
#: the study's LF SPT as its text gives it (force [N], displacement [m]), and the experimental
#: average's stiffness [N/m]
LF_CURVE = (13.0, 0.3e-3)
EXPERIMENT_STIFFNESS = 3.8e4
COST_RATIO_SPT = 1.4
COST_RATIO_MPT = 3.3
