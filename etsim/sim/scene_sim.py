"""Advance a built scene to a sim time: kinematic bodies exactly, free bodies by MuJoCo integration."""

from __future__ import annotations

import mujoco
import numpy as np

from etsim.errors import EtsimError
from etsim.geometry import MJ_TO_CV, make_pose, matrix_to_quat_wxyz, quat_wxyz_to_matrix
from etsim.scene.build import BuiltScene
from etsim.scene.trajectory import Trajectory


class SceneSim:
    """Owns the ``MjData`` of a scene and its clock.

    Mocap bodies (the rig, objects on paths) are placed at their exact pose for the requested time.
    Free bodies are integrated with the model's fixed timestep up to the last step not after that
    time, so their state lags the clock by less than one timestep (the renderer and the ground truth
    read the same ``MjData``, so they never disagree). The rig follows the scene's trajectory unless a
    controller gives it another one (:meth:`drive_rig`).
    """

    def __init__(self, scene: BuiltScene) -> None:
        self.scene = scene
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        self.rig_trajectory: Trajectory = scene.trajectory
        self.reset()

    @property
    def time(self) -> float:
        """Current sim time in seconds."""
        return self._t

    def reset(self) -> None:
        """Return to t = 0 with every free body at its initial state and the rig on the scene's trajectory."""
        mujoco.mj_resetData(self.model, self.data)
        self.rig_trajectory = self.scene.trajectory
        for obj in self.scene.spec.objects:
            motion = obj.motion
            if motion.kind == "free":
                jnt = self.model.body(obj.name).jntadr[0]
                dof, adr = self.model.jnt_dofadr[jnt], self.model.jnt_qposadr[jnt]
                R_wb = quat_wxyz_to_matrix(self.data.qpos[adr + 3 : adr + 7])
                self.data.qvel[dof : dof + 3] = motion.linear_velocity
                # the spec gives the spin in the world frame; a free joint's angular velocity is local
                self.data.qvel[dof + 3 : dof + 6] = R_wb.T @ np.radians(motion.angular_velocity_deg_s)
        self._t = 0.0
        self._place_kinematic(0.0)
        mujoco.mj_forward(self.model, self.data)

    def advance_to(self, t: float) -> None:
        """Move the sim clock forward to ``t`` seconds (never backward: call :meth:`reset` instead)."""
        if not np.isfinite(t) or t < self._t:
            raise EtsimError(f"sim time must not go backward or be non-finite: at {self._t} s, asked {t} s")
        if self.scene.has_free_bodies:
            dt = self.model.opt.timestep
            while self.data.time + dt <= t + 1e-12:
                self._place_kinematic(self.data.time)
                mujoco.mj_step(self.model, self.data)
        self._settle(t)

    def drive_rig(self, trajectory: Trajectory) -> None:
        """Move the rig along ``trajectory`` from the current time on (a controller's command).

        Its pose now should be the rig's present pose, or the rig jumps; the renderer's pacing reads its
        twist (:func:`etsim.render.flow.camera_twist`).
        """
        self.rig_trajectory = trajectory
        self._settle(self._t)

    def _settle(self, t: float) -> None:
        """Set the clock to ``t``, place the kinematic bodies there and update poses and cameras."""
        self._t = float(t)
        self._place_kinematic(self._t)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def _place_kinematic(self, t: float) -> None:
        """Set every mocap body (rig included) to its trajectory pose at ``t``."""
        self._set_mocap(self.scene.rig_mocap_id, self.rig_trajectory.pose(t))
        for body in self.scene.moving:
            self._set_mocap(body.mocap_id, body.trajectory.pose(t))

    def _set_mocap(self, mocap_id: int, T_wb: np.ndarray) -> None:
        self.data.mocap_pos[mocap_id] = T_wb[:3, 3]
        self.data.mocap_quat[mocap_id] = matrix_to_quat_wxyz(T_wb[:3, :3])

    def camera_pose(self, index: int = 0) -> np.ndarray:
        """``T_wc`` (4, 4) in the OpenCV convention of rig camera ``index`` (0 left, 1 right)."""
        cam = self.scene.camera_ids[index]
        R_wc_mj = self.data.cam_xmat[cam].reshape(3, 3)
        return make_pose(R_wc_mj @ MJ_TO_CV, self.data.cam_xpos[cam].copy())

    def state(self, spec: mujoco.mjtState = mujoco.mjtState.mjSTATE_INTEGRATION) -> np.ndarray:
        """The MuJoCo state vector (for resuming a long job after a kill)."""
        out = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, out, spec)
        return out

    def restore(
        self, state: np.ndarray, t: float, spec: mujoco.mjtState = mujoco.mjtState.mjSTATE_INTEGRATION
    ) -> None:
        """Put the sim back at clock ``t`` with a state from :meth:`state`."""
        mujoco.mj_setState(self.model, self.data, np.asarray(state, dtype=np.float64), spec)
        self._settle(t)
