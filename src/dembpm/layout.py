"""Named layouts of everything the compiled code indexes: one source for each slot, column,
code and id.  Python fills the arrays through these names, kernels read them through these
names; no literal index is used for any of them anywhere else.

This module imports nothing: the physics laws (lowest layer), the engine and the diagnostics
all read their ids from here.  Numba treats these module-level integers as compile-time
constants, so naming them costs nothing in the kernels.
"""

# ---------------------------------------------------------------- contact models (per material pair)
# ids of the built-in models; the registry of every model (names, laws, parameters, time-step
# rules) is physics.contact.CONTACT_MODELS
HERTZ_MINDLIN = 0          # theory.md (14)-(19), (21)-(23)
HOOKE = 1                  # linear spring-dashpot, theory.md (20)-(23)

# ---------------------------------------------------------------- pair table: (M, M, N_PAIR_COLUMNS) float64
# the columns every model reads, then N_MODEL_COEFFS slots that the pair's model owns (their
# meaning is the model's: ContactModel.coefficients in physics.contact)
P_MODEL = 0                # contact model id (above), stored as a float
P_BETA = 1                 # damping ratio β [-] from the restitution, theory.md (13)
P_MU_S = 2                 # sliding friction μ_s [-]
P_MU_R = 3                 # rolling friction μ_r [-]
P_COEF = 4                 # first of the model's coefficient slots (Hertz–Mindlin: E*, G* [Pa]; Hooke: k_n, k_t [N/m])
N_MODEL_COEFFS = 4         # coefficient slots per pair (the most a model may own)
N_PAIR_COLUMNS = P_COEF + N_MODEL_COEFFS

# ---------------------------------------------------------------- wall kinds, theory.md (24), (25)
PLANE = 0                  # infinite plane through p, normal a towards the particles
CYLINDER = 1               # inner surface of a cylinder, axis through p along a, radius R_c

# ---------------------------------------------------------------- bond laws and break causes
ELASTIC = 0                # theory.md (37)
ELASTO_PLASTIC = 1         # theory.md (38)
MICRO_CRACKING = 2         # theory.md (39)
LAW_NAMES = {ELASTIC: "elastic", ELASTO_PLASTIC: "elasto-plastic", MICRO_CRACKING: "micro-cracking"}

CAUSE_NONE = 0             # bond state 0 = active; any other state is the cause of its break
CAUSE_TENSION_STRAIN = 1
CAUSE_COMPRESSION_STRAIN = 2
CAUSE_NORMAL_STRESS = 3
CAUSE_SHEAR_STRESS = 4
CAUSE_LEFT_DOMAIN = 5      # one of its particles left the domain and was removed
CAUSE_DRAW_DUE = -1        # (never stored) bond_step without draws: a random draw is due, call it again with draws
CAUSE_NAMES = {CAUSE_TENSION_STRAIN: "tension strain", CAUSE_COMPRESSION_STRAIN: "compression strain",
               CAUSE_NORMAL_STRESS: "normal stress", CAUSE_SHEAR_STRESS: "shear stress",
               CAUSE_LEFT_DOMAIN: "left domain"}

# ---------------------------------------------------------------- particle motion state (array ``fixed``, int8)
MOTION_FREE = 0            # integrates its forces
MOTION_FIXED = 1           # moves with its prescribed velocity, ignores forces
MOTION_REMOVED = 2         # left the domain: removed (no contacts, no bonds, no motion)
MOTION_LEAVING = 3         # left the domain in this step (transient, within one step)
MOTION_THROUGH = 4         # pushed through a wall in this step (transient, within one step; see OVERLAP_CONTINUE)

# ---------------------------------------------------------------- bond-type table: (T, N_TYPE_COLUMNS) float64
T_LAW = 0                  # law id (above)
T_E = 1                    # Young's modulus E_b [Pa]
T_G = 2                    # shear modulus G_b [Pa]
T_SIG_Y = 3                # tensile yield stress [Pa]
T_SIG_YC = 4               # compressive yield stress [Pa]
T_EPS_B = 5                # tensile breakage strain [-]
T_EPS_BC = 6               # compressive breakage strain [-] (inf = off)
T_SIG_MAX = 7              # elastic law: normal strength [Pa]
T_TAU_MAX = 8              # elastic law: shear strength [Pa]
T_W = 9                    # micro-cracking: damage factor scale W [-]
T_SHEAR = 10               # elasto-plastic: shear cap on/off; micro-cracking: shear drop on/off
N_TYPE_COLUMNS = 11

# ---------------------------------------------------------------- float parameters fp (N_FP,)
FP_DT = 0                  # time step [s]
FP_GX = 1                  # gravity / mass scaling [m/s²], x, y, z in FP_GX .. FP_GX + 2
FP_GY = 2
FP_GZ = 3
FP_SKIN = 4                # Verlet skin [m]
FP_GUARD = 5               # overlap guard [fraction of the smaller radius]
FP_LO = 6                  # domain lower corner [m], 3 slots FP_LO .. FP_LO + 2
FP_HI = 9                  # domain upper corner [m], 3 slots
FP_CELL = 12               # linked-cell edge [m], 3 slots
FP_REMOVED_KE = 15         # kinetic energy carried off by removed particles [J]
FP_REMOVED_P = 16          # momentum carried off by removed particles [kg m/s], 3 slots
N_FP = 19

# ---------------------------------------------------------------- integer parameters and flags ip (N_IP,)
IP_SEED = 0                # seed of every random draw
IP_BONDED_CONTACTS = 1     # 1: contacts act between bonded particles
IP_FIRST = 2               # 1 until the first step (half kick) is done
IP_NCELL = 3               # cells per axis, 3 slots IP_NCELL .. IP_NCELL + 2
IP_REBUILD = 6             # 1: rebuild the neighbour list before the next step
IP_NREBUILD = 7            # rebuilds so far
IP_RESUME_MID = 8          # 1: resume the interrupted step after its bond stage (log was full)
IP_STAGES = 9              # stage mask (profiling; a normal run has ALL_STAGES)
IP_THREADS = 10            # threads the step shares its work among (one block range each)
IP_PBLOCK = 11             # particles per particle block
IP_REMOVE_ESCAPED = 12     # 1: a particle leaving the domain is removed (MUSEN); 0: the run stops
IP_ROLLING_LIMIT = 13      # 1: the rolling torque never reverses a spin within a step (22a); 0: in full (MUSEN)
IP_ONE_MATERIAL = 14       # the material every particle has (one pair-table row for all their contacts); -1: several
IP_OVERLAP_POLICY = 15     # what an overlap beyond the guard does (OVERLAP_* below)
N_IP = 16

# overlap policies (IP_OVERLAP_POLICY; engine.bodies.pair_overlap_stops, wall_overlap)
OVERLAP_STOP = 0           # a contact overlap beyond the guard stops the run (unstable)
OVERLAP_CONTINUE = 1       # as MUSEN: pair overlaps go on (their largest is in the outputs); a particle
                           # pushed into a wall beyond the guard is pushed through it: removed, counted
OVERLAP_POLICIES = {"stop": OVERLAP_STOP, "continue": OVERLAP_CONTINUE}
# what a wall contact's overlap means (engine.bodies.wall_overlap)
WALL_OK = 0
WALL_STOP = 1              # beyond the guard: the run stops
WALL_THROUGH = 2           # beyond the guard, policy continue: the particle is removed at the end of the step

# ---------------------------------------------------------------- per-element result slots
# Each contact and each bond writes its loads to its own slots; each particle then gathers
# them in a fixed order (engine/bodies.py, gather_loads) — on the CPU and on the GPU alike.
# a neighbour entry's results res (entries, N_RC): contact_force's loads, in its order
RC_F = 0                   # 3: force on the owner i [N] (the partner receives −F)
RC_C = 3                   # 3: n × F_t [N]: the torque on each body is its radius times this
                           #    plus its rolling torque (physics.contact.body_torque)
RC_MR = 6                  # μ_r |F_n,el| [N]: its rolling torque's size per metre of radius
N_RC = 7
# a bond's results bres (bonds, N_RB)
RB_FL = 0                  # 3: force on L [N] (R receives −F)
RB_TL = 3                  # 3: torque on L [N m]
RB_TR = 6                  # 3: torque on R [N m]
N_RB = 9
# a bond that broke in this step exerts no load: its slots hold the break record instead
RB_BREAK_POS = 0           # 3: midpoint of its particles at the start of the step [m]
RB_BREAK_STRAIN = 3        # strain at the break [-]

# stage mask bits
STAGE_CONTACTS = 1
STAGE_BONDS = 2
STAGE_INTEGRATE = 4
ALL_STAGES = STAGE_CONTACTS | STAGE_BONDS | STAGE_INTEGRATE

# what a particle's integration found (engine.bodies.integrate_particle; each backend reports it its own way)
MOVED_OK = 0
MOVED_NONFINITE = 1        # NaN or Inf in its position or velocity
MOVED_OUTSIDE = 2          # it left the domain

# ---------------------------------------------------------------- status vector (N_STATUS,) int64
S_CODE = 0                 # status code (below)
S_STEP = 1                 # step at which the code was set
S_NEED = 2                 # size a buffer needs (overflow codes)
S_I = 3                    # instability: internal slot of the particle
S_CAUSE = 4                # instability cause (below)
S_J = 5                    # instability: partner slot, −1 − wall, or NO_PARTNER
S_LOGN = 6                 # entries in the broken-bond log
S_RESUME = 7               # log full: bond index at which collecting resumes
S_NREMOVED = 8             # particles removed so far (left the domain or pushed through a wall)
S_NTHROUGH = 9             # of those, the particles pushed through a wall
N_STATUS = 10

# status codes (returned by the rebuild and set in S_CODE)
ST_OK = 0
ST_NBR_OVERFLOW = 1        # neighbour list too small: Python enlarges it, the step repeats
ST_LIVE_OVERFLOW = 2       # live-history buffer too small: as above
ST_LOG_FULL = 3            # broken-bond log full: Python enlarges it, the step resumes
ST_UNSTABLE = 4            # NaN, domain or overlap guard: Python raises SimulationError

# instability causes (S_CAUSE)
ERR_NONE = 0
ERR_NAN = 1
ERR_DOMAIN = 2
ERR_OVERLAP = 3
ERR_NAMES = {ERR_NAN: "NaN or Inf in position or velocity", ERR_DOMAIN: "particle left the domain",
             ERR_OVERLAP: "overlap beyond the guard fraction of the radius"}
NO_PARTNER = -(2 ** 40)    # partner of a NaN or domain error

# per-block error record blk_err (blocks, N_ERR)
E_CODE = 0
E_I = 1
E_J = 2
E_LEFT = 3                 # particles of the block removed at the end of this step (left the domain or
                           # pushed through a wall)
E_ENTRY = 4                # overlap error: its neighbour entry (the smallest is kept)
N_ERR = 5

# ---------------------------------------------------------------- diagnostics vector (N_DIAG,) float64
D_KE_TRANS = 0             # translational kinetic energy [J]
D_KE_ROT = 1               # rotational kinetic energy [J]
D_E_BOND = 2               # elastic energy in active bonds [J]
D_E_CONTACT = 3            # elastic energy in contacts [J]
D_N_BONDS = 4              # active bonds
D_N_PP = 5                 # overlapping particle pairs
D_N_PW = 6                 # overlapping particle-wall pairs
D_OV_SUM = 7               # sum of overlaps [m]
D_OV_MAX = 8               # largest overlap [m]
D_PX = 9                   # linear momentum [kg m/s], 3 slots
D_PY = 10
D_PZ = 11
D_LX = 12                  # angular momentum about the origin [kg m²/s], 3 slots
D_LY = 13
D_LZ = 14
N_DIAG = 15

# ---------------------------------------------------------------- CUDA backend control vector ctl (N_CTL,) int64
CTL_DONE = 0               # steps completed in this call
CTL_ERRKEY = 1             # smallest error key of this step (atomic min; NO_ERROR_KEY: none)
CTL_LEAVING = 2            # 1: a particle left the domain in this step
CTL_BROKE = 3              # 1: a bond broke in this step
CTL_REBUILD = 4            # copy of ip[IP_REBUILD] for the host (read once per step)
CTL_CODE = 5               # copy of status[S_CODE] for the host
CTL_HALT = 6               # 1: the step's kernels do nothing (a rebuild is due, or the run became
                           # unstable) until the host has acted: steps are launched in bursts
                           # without waiting, and the host reads ctl once per burst
N_CTL = 7
NO_ERROR_KEY = 2 ** 62
ERRKEY_SHIFT = 2 ** 40     # error key = (block · 2 + rank) · ERRKEY_SHIFT + index (rank 0: NaN/domain
                           # of particle index, 1: overlap of neighbour entry index)

# CUDA backend: the systems advanced together (members of a batch; one for a lone simulation).
# float table mfp (members, N_MF)
MF_LO = 0                  # domain lower corner [m], 3 slots
MF_HI = 3                  # domain upper corner [m], 3 slots
MF_CELL = 6                # linked-cell edge [m], 3 slots
MF_SKIN = 9                # Verlet skin [m]
MF_GUARD = 10              # overlap guard [fraction of the smaller radius]
MF_REMOVED_KE = 11         # kinetic energy carried off by removed particles [J]
MF_REMOVED_P = 12          # momentum carried off [kg m/s], 3 slots
N_MF = 15
# integer table mip (members, N_MI)
MI_NCELL = 0               # cells per axis, 3 slots
MI_CELL0 = 3               # its first cell in the merged cell array
MI_P0 = 4                  # its first particle slot
MI_WALL0 = 5               # its first wall
MI_NWALL = 6               # its walls
MI_PBLOCK = 7              # particles per particle block
MI_BLOCK0 = 8              # its first particle block
MI_NBLOCK = 9              # its particle blocks
MI_SEED = 10               # its seed (bond random draws)
MI_NREMOVED = 11           # its particles removed so far
MI_OVERLAP_POLICY = 12     # its overlap policy (OVERLAP_*)
MI_NTHROUGH = 13           # of its removed particles, those pushed through a wall
N_MI = 14

# ---------------------------------------------------------------- torque accumulator t (N, N_TORQUE)
TQ_X = 0                   # torque [N m], x, y, z in TQ_X .. TQ_X + 2 (rolling torque included)
TQ_ROLL = 3                # Σ over the particle's contacts of μ_r R |F_n,el| [N m]: the rolling part's
                           # magnitude, along −ω/|ω| (theory.md (22)); the integrator limits it (22a)
N_TORQUE = 4

# ---------------------------------------------------------------- CPU batch backend (engine/lane_kernels.py)
# Members of one granule in member-innermost arrays ([element, component, member]); per member an
# integer row li (members, N_LI) and a float row lf (members, N_FP: the FP_* slots it owns — gravity,
# removed energy and momentum — the shared ones are read from the shared fp).
LI_ACTIVE = 0              # 1: the member steps; 0: it has finished, or became unstable (the step loop
                           # clears it then; the host sets it)
LI_STEP = 1                # its global step
LI_FIRST = 2               # 1 until its first step (half kick) is done
LI_SEED = 3                # its seed (bond random draws)
LI_NREBUILD = 4            # neighbour-list rebuilds while it was active
N_LI = 5
# per-lane accumulators of one particle's loads (lane_kernels.lane_particles), rows of acc (N_ACC, members)
ACC_F = 0                  # 3: force
ACC_C = 3                  # 3: Σ n × F_t of the contacts it is the partner of
ACC_MR = 6                 # Σ μ_r |F_n,el| of those
ACC_OF = 7                 # 3: the sum of its own contacts' forces
ACC_OC = 10                # 3: Σ n × F_t of its own contacts
ACC_OMR = 13               # Σ μ_r |F_n,el| of its own contacts
ACC_T = 14                 # 3: torque (the contacts', by body_torque, then its bonds' added)
ACC_ROLL = 17              # the rolling part's size (body_torque)
N_ACC = 18
