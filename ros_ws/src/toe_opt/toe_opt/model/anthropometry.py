"""Segment parameters of the planar walkers, from height and mass (SI units).

Lengths and masses follow the paper's Table 1 (height H [m], body mass W [kg]):

==========================  =========================  ===============================
segment                     length [m]                 mass [kg]
==========================  =========================  ===============================
HAT (head-arms-trunk)       (1.000 - 0.530) H          0.678 W
thigh                       (0.530 - 0.285) H          0.100 W
shank                       (0.285 - 0.039) H          0.061 W
foot height (ankle above    0.039 H + 0.07             7-link: 0.0145 W + 1.065
sole)                                                  9-link: 0.0145 W + 0.865
foot length                 7-link 0.28, 9-link 0.20   (9-link foot: heel to MTP)
toe (9-link)                0.08                       0.2
==========================  =========================  ===============================

The "+ 0.07 m" and "+ 1.065 / 0.865 kg" terms are read as the simulation boot's sole and
mass (0.865 + 0.2 kg toe = 1.065 kg, the same boot with a toe joint).

Where the paper is silent the values below are ours, from Winter (Biomechanics and Motor
Control of Human Movement, 4th ed., Table 4.1) where that table has them:
centre-of-mass positions (fraction of segment length from the proximal joint) thigh 0.433,
shank 0.433, foot 0.5; radii of gyration about the COM (fraction of segment length) thigh
0.323, shank 0.302, foot 0.475. HAT: COM 0.38 of the HAT length above the hip and radius of
gyration 0.30 of it (Winter's 0.626/0.496 of the trochanter-shoulder length rescaled to the
hip-to-vertex length used here). Ankle 0.25 of the total foot length in front of the heel;
foot COM 0.4 of the foot height above the sole. Toe: COM at mid-length, radius of gyration 0.3.
Every field is overridable: ``Anthropometry.from_subject(1.83, 80, ankle_from_heel=0.06)``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

G = 9.81  # gravitational acceleration [m/s^2]

MODELS = ('7link', '9link')


@dataclass(frozen=True)
class Anthropometry:
    """All geometric and inertial parameters of one walker model (SI units)."""

    model: str
    height_m: float
    mass_kg: float
    # lengths [m]
    hat_length: float
    thigh_length: float
    shank_length: float
    foot_height: float          # ankle joint above the sole
    foot_length: float          # heel to front of the rigid foot (7-link) / to MTP (9-link)
    toe_length: float           # MTP to toe tip; 0 for the 7-link model
    ankle_from_heel: float      # horizontal distance heel -> ankle
    mtp_from_heel: float        # horizontal distance heel -> MTP (7-link: a point on the foot)
    # masses [kg]
    hat_mass: float
    thigh_mass: float
    shank_mass: float
    foot_mass: float
    toe_mass: float
    # COM positions (fraction of length from proximal joint) and radii of gyration (fraction)
    hat_com: float = 0.38
    thigh_com: float = 0.433
    shank_com: float = 0.433
    foot_com_x: float = 0.5     # fraction of foot_length in front of the heel
    foot_com_z: float = 0.4     # fraction of foot_height above the sole
    toe_com: float = 0.5
    hat_gyration: float = 0.30
    thigh_gyration: float = 0.323
    shank_gyration: float = 0.302
    foot_gyration: float = 0.475
    toe_gyration: float = 0.3

    @classmethod
    def from_subject(cls, height_m: float = 1.83, mass_kg: float = 80.0, model: str = '9link',
                     **overrides) -> 'Anthropometry':
        """Table 1 values for a subject; keyword overrides replace any field."""
        if model not in MODELS:
            raise ValueError(f'unknown model {model!r}; expected one of {MODELS}')
        if not 1.0 <= height_m <= 2.3:
            raise ValueError(f'height {height_m} m outside [1.0, 2.3] m')
        if not 30.0 <= mass_kg <= 200.0:
            raise ValueError(f'mass {mass_kg} kg outside [30, 200] kg')
        p = cls(**cls._table1(float(height_m), float(mass_kg), model))
        return replace(p, **overrides) if overrides else p

    @staticmethod
    def _table1(H, W, model: str) -> dict:
        """Table 1 fields from height H and mass W (floats or CasADi symbols)."""
        nine = model == '9link'
        total_foot = 0.28
        return dict(
            model=model, height_m=H, mass_kg=W,
            hat_length=(1.0 - 0.530) * H, thigh_length=(0.530 - 0.285) * H,
            shank_length=(0.285 - 0.039) * H, foot_height=0.039 * H + 0.07,
            foot_length=0.20 if nine else total_foot, toe_length=0.08 if nine else 0.0,
            ankle_from_heel=0.25 * total_foot, mtp_from_heel=0.20,
            hat_mass=0.678 * W, thigh_mass=0.100 * W, shank_mass=0.061 * W,
            foot_mass=0.0145 * W + (0.865 if nine else 1.065), toe_mass=0.2 if nine else 0.0,
        )

    def symbolic(self, H, W) -> 'Anthropometry':
        """The same parameters with height and mass replaced by symbols ``H``, ``W``.

        Fields that follow Table 1 become expressions of H and W; fields that were
        overridden keep their numeric value. Lets one NLP serve every subject.
        """
        table = self._table1(self.height_m, self.mass_kg, self.model)
        sym = self._table1(H, W, self.model)
        fields = {k: (sym[k] if k in table and table[k] == getattr(self, k) else getattr(self, k))
                  for k in self.to_dict()}
        fields['height_m'], fields['mass_kg'] = H, W
        return Anthropometry(**fields)

    def is_table1(self) -> bool:
        """True when no Table 1 field is overridden (only H and W set the walker)."""
        table = self._table1(self.height_m, self.mass_kg, self.model)
        return all(getattr(self, k) == v for k, v in table.items())

    @property
    def total_mass(self) -> float:
        """Mass of the walker [kg] (Table 1 fractions plus boots; not exactly ``mass_kg``)."""
        return (self.hat_mass + 2 * (self.thigh_mass + self.shank_mass + self.foot_mass
                                     + self.toe_mass))

    @property
    def leg_length(self) -> float:
        """Hip to sole, standing straight [m]."""
        return self.thigh_length + self.shank_length + self.foot_height

    def to_dict(self) -> dict:
        return asdict(self)
