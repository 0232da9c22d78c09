"""toe_msgs messages of the optimizer node's results (SI units: N m/rad, rad, N m s/rad)."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from toe_msgs.msg import DeviceSpring, StiffnessSchedule, StiffnessSetpoint

from .tuning.schedule import Schedule

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def schedule_msg(s: Schedule, stamp, damping: float) -> StiffnessSchedule:
    """The schedule as toe_msgs/StiffnessSchedule (N m/rad, rad; frame toe_joint)."""
    m = StiffnessSchedule()
    m.header.stamp = stamp
    m.header.frame_id = 'toe_joint'
    m.subject.height_m, m.subject.mass_kg = s.height_m, s.mass_kg
    m.model, m.toe_model = s.model, s.toe_model
    m.sequence, m.speed_m_s = s.sequence, float(s.speed_m_s)
    m.setpoints = [setpoint_msg(sp, damping) for sp in s.setpoints]
    m.push_off_stiffness = s.push_off_nm_per_rad
    m.passive_stiffness, m.passive_verified = s.passive_nm_per_rad, s.passive_verified
    if s.spring is not None:
        m.recommended_spring = DeviceSpring(name=s.spring.name,
                                            thickness_m=s.spring.thickness_m,
                                            stiffness=s.spring.stiffness_nm_per_rad)
    m.profile_phase = [float(v) for v in s.profile_phase]
    m.profile_stiffness = [float(v) for v in s.profile_stiffness]
    m.cost, m.solver_status, m.converged = s.cost, s.status, s.converged
    m.verified, m.verification = s.verified, s.verification
    m.solution_id = s.solution_id
    return m


def setpoint_msg(sp, damping: float) -> StiffnessSetpoint:
    return StiffnessSetpoint(domain_index=sp.index, domain_name=sp.name,
                             phase_start=sp.phase_start, phase_end=sp.phase_end,
                             stiffness=sp.stiffness_nm_per_rad,
                             equilibrium_angle=sp.equilibrium_angle_rad,
                             damping=damping, defined=sp.defined,
                             held_flat=sp.held_flat)


def solver_status(name: str, sched: Schedule | None, state: str, last_problem: str,
                  last_iteration: tuple) -> DiagnosticStatus:
    """The solver's /diagnostics entry: ERROR without a schedule or a solver, WARN for an
    unverified schedule or a last problem, else OK."""
    st = DiagnosticStatus(name=name, hardware_id='toe_opt')
    if state == 'worker died':
        st.level, st.message = DiagnosticStatus.ERROR, f'solver process died; {state}'
    elif sched is None:
        st.level, st.message = DiagnosticStatus.ERROR, f'no schedule ({state})'
    elif not sched.verified:
        st.level = DiagnosticStatus.WARN
        st.message = f'{state}; schedule from an unverified solution ({sched.verification})'
    elif state in ('solving', 'queued') or last_problem:
        st.level = DiagnosticStatus.WARN if last_problem else DiagnosticStatus.OK
        st.message = state + (f'; last problem: {last_problem}'
                              if last_problem else '')
    else:
        st.level, st.message = DiagnosticStatus.OK, state
    it = last_iteration
    st.values = [KeyValue(key='state', value=state),
                 KeyValue(key='solution_id', value=sched.solution_id if sched else ''),
                 KeyValue(key='solver_status', value=sched.status if sched else ''),
                 KeyValue(key='verification', value=sched.verification if sched else ''),
                 KeyValue(key='last_iteration', value=str(it[0])),
                 KeyValue(key='last_objective', value=f'{it[1]:.6g}'),
                 KeyValue(key='last_problem', value=last_problem)]
    return st
