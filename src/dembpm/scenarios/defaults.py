"""Default settings of the scenarios (SI units): the one source that the constructors
(:class:`~dembpm.scenarios.SPT`, :class:`~dembpm.scenarios.MPT`), the command line and the TOML
schema read.  Values follow the study (theory.md, section 10) unless noted."""

from .. import layout as _layout

PRESET = "LF"                  # parameter set
SEED = 0                       # fixes the granule, the specimen and every random draw
BACKEND = "cpu"                # engine backend: "cpu" or "cuda" (NVIDIA GPU, numba-cuda)
THREADS = 1                    # single-threaded by default (safe on shared machines)
OUTPUTS = 400                  # recorded points of a run
SNAPSHOTS = 10                 # particle/bond snapshots (HDF5, ParaView)
OVERLAP_GUARD = 0.95           # fraction of the smaller radius beyond which a run stops
# what an overlap beyond the guard does (engine Simulation's overlap_policy): an SPT stops (an
# SPT that the study ran never reaches it; a calibration point that does is a failed point), an
# MPT goes on as the study's MUSEN runs did — pair overlaps are reported, a sphere pushed
# through a wall is removed and counted (theory.md (48c)); both still stop on NaN or energy growth
SPT_OVERLAP_POLICY = "stop"
MPT_OVERLAP_POLICY = "continue"
OVERLAP_POLICIES = tuple(_layout.OVERLAP_POLICIES)   # the engine's names, one source
ENERGY_GROWTH_FACTOR = 2.0     # an MPT whose kinetic energy exceeds this x all the energy put in has blown up
CHECKPOINT_EVERY = 50          # outputs between checkpoints

SPT_VELOCITY = 0.01            # m/s, punch (study: 10 mm/s)
SPT_MAX_STRAIN = 0.35          # punch travel / granule height (study)
SPT_DROP = 0.3                 # force drop that marks the crushing point, theory.md (46)
SPT_CRUSH_MARGIN = 0.1         # travel (fraction of the granule height) a steepest bond loss must stand
                               # before rule (46) decides it
SPT_STOP_AT_CRUSH = False      # stop an SPT at the output where its crushing point is decided

# calibration SPTs (the calibration's problem and its TOML [spt] table): the cheapest setting that
# docs/results/convergence found equivalent to the study's (5e-8 s, 10 mm/s) at the study's LF
# parameters and at a calibrated set, theory.md (55)
CALIBRATION_VELOCITY = 0.025   # m/s, punch
CALIBRATION_MAX_DT = 1e-7      # s: the advised step, but no larger than this

MPT_TARGET_MASS = 7.1e-3       # kg of granules (study), used when no count is given
MPT_CYLINDER_DIAMETER = 50e-3  # m, inner diameter (study)
MPT_HEIGHT = 14.3e-3           # m, fill height (the study's bed height)
MPT_VELOCITY = 0.1             # m/s, punch (study)
MPT_DISPLACEMENT = 11e-3       # m, punch travel (study)
MPT_STUDY_THRESHOLD_N = 1e3    # N, force from which the study counts strain, on its 50 mm cylinder
# Pa, the same threshold as a stress (1 kN on the 50 mm cylinder = 0.509 MPa): the default for any
# cylinder, so that a scaled-down cylinder counts strain from the same stress (theory.md (48))
MPT_THRESHOLD_STRESS = MPT_STUDY_THRESHOLD_N / (3.141592653589793 * 0.25 * MPT_CYLINDER_DIAMETER ** 2)
MPT_REPORT_STRAINS = (0.10, 0.20)  # strains from the threshold at which the summary gives the stress
MPT_BED = "packed"             # "packed" (placed in the cylinder) or "poured" (settled under gravity)
MPT_SETTLED_FRACTION = 1e-3    # poured bed: settled when kinetic energy < this x potential energy released
MPT_POUR = "spheres"           # poured bed: "spheres" (each granule falls as one sphere first) or "granules"
MPT_MAX_SETTLE_TIME = 1.0      # s (simulated): a poured bed that has not settled by then is an error
