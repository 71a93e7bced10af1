//! The physics of the dynamics algorithms, checked on humotion's human arm and on a second,
//! independently built robot with real inertial data (the KUKA iiwa URDF of pybullet_data,
//! vendored in `robots/`). Every check follows from mechanics alone; no reference values.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use humotion_model::nalgebra::{DMatrix, Isometry3, Matrix6xX, Vector3};
use humotion_model::{Chain, IkOptions, ModelError, Workspace, human_arm, pose_from_rpy};

fn iiwa() -> Chain {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/kuka_iiwa.urdf");
    Chain::from_urdf_file(&path, Some("lbr_iiwa_link_0"), Some("lbr_iiwa_link_7")).unwrap()
}

fn robots() -> Vec<(&'static str, Chain)> {
    vec![("human arm", human_arm()), ("iiwa", iiwa())]
}

/// Deterministic uniform numbers in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn vector(&mut self, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| self.next() * scale).collect()
    }
    /// A posture inside the joint limits (or within ±2 rad for unlimited joints).
    fn posture(&mut self, chain: &Chain) -> Vec<f64> {
        chain
            .joints()
            .iter()
            .map(|j| {
                let (lo, hi) = (j.lower.max(-2.0), j.upper.min(2.0));
                lo + (self.next() + 1.0) / 2.0 * (hi - lo)
            })
            .collect()
    }
}

fn mass_matrix(chain: &Chain, ws: &mut Workspace, q: &[f64]) -> DMatrix<f64> {
    chain.update(ws, q, &vec![0.0; q.len()]).unwrap();
    chain.mass_matrix(ws).clone()
}

#[test]
fn the_human_arm_has_de_levas_segments() {
    let arm = human_arm();
    assert_eq!(arm.dof(), 7);
    let names: Vec<&str> = arm.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "shoulder_flexion",
            "shoulder_abduction",
            "shoulder_rotation",
            "elbow_flexion",
            "pronation",
            "wrist_flexion",
            "wrist_deviation"
        ]
    );
    // 2.71 + 1.62 + 0.61 % of 73 kg.
    assert!((arm.total_mass() - 0.0494 * 73.0).abs() < 1e-3, "{}", arm.total_mass());
    let mut ws = Workspace::new(&arm);
    // Elbow flexed 90°: the forearm and hand point forward (+x) from the elbow.
    let q = [0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0];
    arm.update(&mut ws, &q, &[0.0; 7]).unwrap();
    let hand = arm.frame_pose(&ws, &arm.tip()).translation.vector;
    let expected = Vector3::new(0.2689 + 0.0862, -0.18, 0.10 - 0.2817);
    assert!((hand - expected).norm() < 1e-12, "{hand}");
    // Elbow frame, used by the controllers' repulsion points, is where the upper arm ends.
    let elbow = arm.frame_pose(&ws, &arm.frame("elbow_link").unwrap()).translation.vector;
    assert!((elbow - Vector3::new(0.0, -0.18, 0.10 - 0.2817)).norm() < 1e-12);
}

#[test]
fn the_mass_matrix_is_symmetric_positive_definite() {
    for (name, chain) in robots() {
        let mut ws = Workspace::new(&chain);
        let mut rng = Lcg(1);
        for _ in 0..50 {
            let q = rng.posture(&chain);
            let m = mass_matrix(&chain, &mut ws, &q);
            assert!((&m - m.transpose()).amax() < 1e-12, "{name}: not symmetric");
            let eigen = m.clone().symmetric_eigenvalues();
            assert!(eigen.min() > 0.0, "{name}: eigenvalues {eigen}");
        }
    }
}

#[test]
fn inverse_dynamics_equals_m_qdd_plus_c_qd_plus_g() {
    for (name, chain) in robots() {
        let n = chain.dof();
        let mut ws = Workspace::new(&chain);
        let mut rng = Lcg(2);
        for _ in 0..50 {
            let (q, qd, qdd) = (rng.posture(&chain), rng.vector(n, 2.0), rng.vector(n, 5.0));
            let mut tau = vec![0.0; n];
            chain.rnea(&mut ws, &q, &qd, &qdd, &mut tau).unwrap();
            let m = chain.mass_matrix(&mut ws).clone();
            let mut c = DMatrix::zeros(n, n);
            chain.coriolis_matrix(&ws, &mut c);
            let mut g = vec![0.0; n];
            chain.gravity_torques(&mut ws, &mut g);
            let expected = &m * DMatrix::from_column_slice(n, 1, &qdd)
                + &c * DMatrix::from_column_slice(n, 1, &qd)
                + DMatrix::from_column_slice(n, 1, &g);
            let scale = tau.iter().fold(1.0f64, |a, t| a.max(t.abs()));
            for i in 0..n {
                assert!(
                    (tau[i] - expected[i]).abs() < 1e-10 * scale,
                    "{name} joint {i}: {} vs {}",
                    tau[i],
                    expected[i]
                );
            }
            // RNEA at rest is gravity alone.
            let mut rest = vec![0.0; n];
            chain.rnea(&mut ws, &q, &vec![0.0; n], &vec![0.0; n], &mut rest).unwrap();
            for i in 0..n {
                assert!((rest[i] - g[i]).abs() < 1e-12 * scale);
            }
        }
    }
}

#[test]
fn m_dot_minus_two_c_is_skew_symmetric() {
    for (name, chain) in robots() {
        let n = chain.dof();
        let mut ws = Workspace::new(&chain);
        let mut rng = Lcg(3);
        for _ in 0..30 {
            let (q, qd) = (rng.posture(&chain), rng.vector(n, 2.0));
            let h = 1e-6;
            let shifted = |s: f64| q.iter().zip(&qd).map(|(a, b)| a + s * h * b).collect::<Vec<_>>();
            let m_dot = (mass_matrix(&chain, &mut ws, &shifted(1.0))
                - mass_matrix(&chain, &mut ws, &shifted(-1.0)))
                / (2.0 * h);
            chain.update(&mut ws, &q, &qd).unwrap();
            let mut c = DMatrix::zeros(n, n);
            chain.coriolis_matrix(&ws, &mut c);
            let s = &m_dot - &c * 2.0;
            let asymmetry = (&s + s.transpose()).amax();
            assert!(asymmetry < 1e-7 * (1.0 + m_dot.amax()), "{name}: |S + Sᵀ| = {asymmetry:e}");
            assert!(m_dot.amax() > 1e-3, "{name}: the test must move the mass matrix");
        }
    }
}

/// RK4 on the state (q, q̇) with zero torque.
fn free_motion_energy_drift(chain: &Chain, q0: &[f64], qd0: &[f64], dt: f64, steps: usize) -> (f64, f64) {
    let n = chain.dof();
    let mut ws = Workspace::new(chain);
    let zero = vec![0.0; n];
    let acceleration = |ws: &mut Workspace, q: &[f64], qd: &[f64]| {
        let mut qdd = vec![0.0; n];
        chain.update(ws, q, qd).unwrap();
        chain.forward_dynamics(ws, &zero, &mut qdd).unwrap();
        qdd
    };
    let energy = |ws: &mut Workspace, q: &[f64], qd: &[f64]| {
        chain.update(ws, q, qd).unwrap();
        chain.kinetic_energy(ws) + chain.potential_energy(ws)
    };
    let (mut q, mut qd) = (q0.to_vec(), qd0.to_vec());
    let e0 = energy(&mut ws, &q, &qd);
    let mut worst: f64 = 0.0;
    let axpy = |a: &[f64], k: &[f64], s: f64| a.iter().zip(k).map(|(x, y)| x + s * y).collect::<Vec<_>>();
    for _ in 0..steps {
        let k1v = acceleration(&mut ws, &q, &qd);
        let k1q = qd.clone();
        let (q2, v2) = (axpy(&q, &k1q, dt / 2.0), axpy(&qd, &k1v, dt / 2.0));
        let k2v = acceleration(&mut ws, &q2, &v2);
        let (q3, v3) = (axpy(&q, &v2, dt / 2.0), axpy(&qd, &k2v, dt / 2.0));
        let k3v = acceleration(&mut ws, &q3, &v3);
        let (q4, v4) = (axpy(&q, &v3, dt), axpy(&qd, &k3v, dt));
        let k4v = acceleration(&mut ws, &q4, &v4);
        for i in 0..n {
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
        worst = worst.max((energy(&mut ws, &q, &qd) - e0).abs());
    }
    chain.update(&mut ws, &q, &qd).unwrap();
    (worst, chain.kinetic_energy(&ws))
}

#[test]
fn energy_is_conserved_without_torque_or_friction() {
    for (name, mut chain) in robots() {
        for joint in chain.joints_mut() {
            joint.damping = 0.0;
        }
        let n = chain.dof();
        let mut rng = Lcg(4);
        let (q, qd) = (rng.posture(&chain), rng.vector(n, 1.0));
        // One second of free swinging under gravity.
        let (drift, kinetic) = free_motion_energy_drift(&chain, &q, &qd, 2e-4, 5000);
        assert!(kinetic > 0.05, "{name}: the arm must be moving (T = {kinetic})");
        assert!(drift < 1e-6, "{name}: energy drifted by {drift:e} J");
    }
}

#[test]
fn the_jacobian_is_the_derivative_of_forward_kinematics() {
    for (name, chain) in robots() {
        let n = chain.dof();
        let mut ws = Workspace::new(&chain);
        let mut rng = Lcg(5);
        let zeros = vec![0.0; n];
        let tip = chain.tip();
        let mut jacobian = Matrix6xX::zeros(n);
        for _ in 0..20 {
            let q = rng.posture(&chain);
            chain.update(&mut ws, &q, &zeros).unwrap();
            chain.frame_jacobian(&ws, &tip, &mut jacobian);
            let h = 1e-6;
            for j in 0..n {
                let mut pose_at = |s: f64| {
                    let mut qs = q.clone();
                    qs[j] += s * h;
                    chain.update(&mut ws, &qs, &zeros).unwrap();
                    chain.frame_pose(&ws, &tip)
                };
                let (plus, minus): (Isometry3<f64>, Isometry3<f64>) = (pose_at(1.0), pose_at(-1.0));
                let linear = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
                let angular = (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * h);
                for r in 0..3 {
                    assert!((jacobian[(r, j)] - linear[r]).abs() < 1e-7, "{name}: linear J[{r},{j}]");
                    assert!((jacobian[(3 + r, j)] - angular[r]).abs() < 1e-7, "{name}: angular J[{r},{j}]");
                }
            }
        }
    }
}

#[test]
fn the_jacobian_transpose_product_is_that_of_the_jacobian() {
    for (name, chain) in robots() {
        let n = chain.dof();
        let mut ws = Workspace::new(&chain);
        let mut rng = Lcg(7);
        let mut jacobian = Matrix6xX::zeros(n);
        for _ in 0..20 {
            let q = rng.posture(&chain);
            chain.update(&mut ws, &q, &vec![0.0; n]).unwrap();
            let v = rng.vector(6, 1.0);
            let (point, force) = (Vector3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]));
            for body in [None, Some(0), Some(n / 2), Some(n - 1)] {
                chain.point_jacobian(&ws, body, &point, &mut jacobian);
                let mut product = vec![0.5; n];
                chain.add_point_jacobian_transpose(&ws, body, &point, &force, &mut product);
                for j in 0..n {
                    let expected = 0.5 + jacobian.fixed_view::<3, 1>(0, j).dot(&force);
                    assert!((product[j] - expected).abs() < 1e-12, "{name}, body {body:?}, joint {j}");
                }
            }
        }
    }
}

#[test]
fn the_pass_for_dynamics_gives_the_same_dynamics_as_the_full_one() {
    for (name, chain) in robots() {
        let n = chain.dof();
        let (mut full, mut lean) = (Workspace::new(&chain), Workspace::new(&chain));
        let mut rng = Lcg(8);
        for _ in 0..10 {
            let (q, qd, tau) = (rng.posture(&chain), rng.vector(n, 2.0), rng.vector(n, 5.0));
            chain.update(&mut full, &q, &qd).unwrap();
            chain.update_for_dynamics_unchecked(&mut lean, &q, &qd);
            let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
            chain.forward_dynamics(&mut full, &tau, &mut a).unwrap();
            chain.forward_dynamics(&mut lean, &tau, &mut b).unwrap();
            assert_eq!(a, b, "{name}: forward dynamics");
            chain.inverse_dynamics(&mut full, &tau, &mut a);
            chain.inverse_dynamics(&mut lean, &tau, &mut b);
            assert_eq!(a, b, "{name}: inverse dynamics");
        }
        // What the lean pass leaves out is not handed out stale.
        let tip = chain.tip();
        let stale =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| chain.frame_velocity(&lean, &tip)));
        assert!(stale.is_err(), "{name}: a velocity query after the pass for dynamics must panic");
    }
}

#[test]
fn jdot_qdot_is_the_derivative_of_j_along_the_motion() {
    for (name, chain) in robots() {
        let n = chain.dof();
        let mut ws = Workspace::new(&chain);
        let mut rng = Lcg(6);
        let tip = chain.tip();
        let mut jacobian = Matrix6xX::zeros(n);
        for _ in 0..20 {
            let (q, qd) = (rng.posture(&chain), rng.vector(n, 2.0));
            chain.update(&mut ws, &q, &qd).unwrap();
            let bias = chain.frame_bias_acceleration(&ws, &tip);
            let twist = chain.frame_velocity(&ws, &tip);
            chain.frame_jacobian(&ws, &tip, &mut jacobian);
            let qd_column = humotion_model::nalgebra::DVector::from_column_slice(&qd);
            let j_qd = &jacobian * &qd_column;
            for r in 0..6 {
                assert!((twist[r] - j_qd[r]).abs() < 1e-12, "{name}: twist = J q̇");
            }
            let h = 1e-6;
            let mut j_at = |s: f64| {
                let qs: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * h * b).collect();
                chain.update(&mut ws, &qs, &qd).unwrap();
                chain.frame_jacobian(&ws, &tip, &mut jacobian);
                &jacobian * &qd_column
            };
            let derivative = (j_at(1.0) - j_at(-1.0)) / (2.0 * h);
            for r in 0..6 {
                assert!(
                    (bias[r] - derivative[r]).abs() < 1e-6,
                    "{name}: J̇q̇[{r}] {} vs {}",
                    bias[r],
                    derivative[r]
                );
            }
        }
    }
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics() {
    for (name, chain) in robots() {
        let n = chain.dof();
        let mut ws = Workspace::new(&chain);
        let mut rng = Lcg(7);
        for _ in 0..30 {
            let (q, qd, qdd) = (rng.posture(&chain), rng.vector(n, 2.0), rng.vector(n, 5.0));
            let mut tau = vec![0.0; n];
            chain.rnea(&mut ws, &q, &qd, &qdd, &mut tau).unwrap();
            // forward_dynamics subtracts the URDF damping, which RNEA does not model.
            for i in 0..n {
                tau[i] += chain.joints()[i].damping * qd[i];
            }
            let mut back = vec![0.0; n];
            chain.forward_dynamics(&mut ws, &tau, &mut back).unwrap();
            for i in 0..n {
                assert!((back[i] - qdd[i]).abs() < 1e-8 * (1.0 + qdd[i].abs()), "{name}: q̈[{i}]");
            }
        }
    }
}

const TWO_LINKS_SPLIT: &str = r#"<robot name="split">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="a"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="weld" type="fixed"><parent link="a"/><child link="b"/><origin xyz="0 0 0.3" rpy="0 0 1.5707963267948966"/></joint>
  <link name="b"><inertial><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="c"><inertial><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"#;

/// The same robot with links a and b merged by hand: mass 2, CoM at 0.2, each half's
/// inertia shifted 0.1 m along z, b's axes turned 90° about z; j2's frame carries the turn.
const TWO_LINKS_MERGED: &str = r#"<robot name="merged">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="ab"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="ab"><inertial><origin xyz="0 0 0.2"/><mass value="2"/>
    <inertia ixx="0.04" iyy="0.04" izz="0.0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="prismatic"><parent link="ab"/><child link="c"/><origin xyz="0 0 0.3" rpy="0 0 1.5707963267948966"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="c"><inertial><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"#;

#[test]
fn fixed_joints_fold_into_one_body_and_prismatic_joints_work() {
    let split = Chain::from_urdf_str(TWO_LINKS_SPLIT, None, None).unwrap();
    let merged = Chain::from_urdf_str(TWO_LINKS_MERGED, None, None).unwrap();
    assert_eq!(split.dof(), 2);
    assert_eq!(split.frame("b").unwrap().body, Some(0), "b is welded to a");
    let (mut ws1, mut ws2) = (Workspace::new(&split), Workspace::new(&merged));
    let mut rng = Lcg(8);
    for _ in 0..10 {
        let (q, qd, qdd) = (rng.vector(2, 1.0), rng.vector(2, 1.0), rng.vector(2, 1.0));
        let (mut t1, mut t2) = ([0.0; 2], [0.0; 2]);
        split.rnea(&mut ws1, &q, &qd, &qdd, &mut t1).unwrap();
        merged.rnea(&mut ws2, &q, &qd, &qdd, &mut t2).unwrap();
        assert!((t1[0] - t2[0]).abs() < 1e-12 && (t1[1] - t2[1]).abs() < 1e-12, "{t1:?} vs {t2:?}");
        assert!((split.mass_matrix(&mut ws1) - merged.mass_matrix(&mut ws2)).amax() < 1e-12);
    }
}

#[test]
fn inverse_kinematics_reaches_reachable_poses_within_limits() {
    let arm = human_arm();
    let rest = [0.2, 0.15, 0.2, 1.4, 0.0, 0.0, 0.0];
    let mut ws = Workspace::new(&arm);
    let mut rng = Lcg(9);
    let tip = arm.tip();
    for _ in 0..20 {
        let q = rng.posture(&arm);
        arm.update(&mut ws, &q, &[0.0; 7]).unwrap();
        let target = arm.frame_pose(&ws, &tip);
        let solution = arm.inverse_kinematics(&tip, &target, &rest, &IkOptions::default()).unwrap();
        assert!(arm.limit_violation(&solution, 1e-12).is_none());
        arm.update(&mut ws, &solution, &[0.0; 7]).unwrap();
        let error = humotion_model::pose_error(&arm.frame_pose(&ws, &tip), &target);
        assert!(error.norm() < 2e-6, "{error}");
    }
    // At the rest posture's own hand pose, the rest posture is the answer.
    arm.update(&mut ws, &rest, &[0.0; 7]).unwrap();
    let target = arm.frame_pose(&ws, &tip);
    let solution = arm.inverse_kinematics(&tip, &target, &rest, &IkOptions::default()).unwrap();
    assert!(solution.iter().zip(&rest).all(|(a, b)| (a - b).abs() < 1e-6), "{solution:?}");
    // Two metres away is out of reach, and the error says by how much.
    let far = pose_from_rpy([2.0, 0.0, 0.0], [0.0; 3]);
    match arm.inverse_kinematics(&tip, &far, &rest, &IkOptions::default()) {
        Err(ModelError::Unreachable { position_error, .. }) => assert!(position_error > 1.0),
        other => panic!("expected Unreachable, got {other:?}"),
    }
}

#[test]
fn bad_models_and_inputs_are_refused_with_the_culprit_named() {
    let err = |text: &str, tip: Option<&str>| Chain::from_urdf_str(text, None, tip).unwrap_err().to_string();
    assert!(err("<robot", None).contains("URDF"));
    assert!(err(TWO_LINKS_SPLIT, Some("nowhere")).contains("`nowhere`"));
    let negative = TWO_LINKS_SPLIT.replace(r#"<mass value="0.5"/>"#, r#"<mass value="-0.5"/>"#);
    let message = err(&negative, None);
    assert!(message.contains("link `c`") && message.contains("mass"), "{message}");
    let impossible = TWO_LINKS_SPLIT
        .replace(r#"ixx="0.001" iyy="0.001" izz="0.001""#, r#"ixx="0.001" iyy="0.001" izz="0.01""#);
    assert!(err(&impossible, None).contains("triangle"));
    let planar = TWO_LINKS_SPLIT.replace(r#"type="prismatic""#, r#"type="planar""#);
    assert!(err(&planar, None).contains("`j2`"));

    let arm = human_arm();
    let mut ws = Workspace::new(&arm);
    let mut q = [0.0; 7];
    q[3] = f64::NAN;
    let message = arm.update(&mut ws, &q, &[0.0; 7]).unwrap_err().to_string();
    assert!(message.contains("elbow_flexion"), "{message}");
    assert!(arm.update(&mut ws, &[0.0; 6], &[0.0; 7]).is_err());
}

/// The smallest eigenvalue of the mass matrix at `q`.
fn smallest_eigenvalue(chain: &Chain, q: &[f64]) -> f64 {
    let mut ws = Workspace::new(chain);
    let m = mass_matrix(chain, &mut ws, q);
    m.symmetric_eigenvalues().min()
}

#[test]
fn massless_links_keep_their_rotational_inertia() {
    // The human arm's intermediate links have no mass but 1e-4 kg·m² about each axis: the
    // bodies they are folded into carry that inertia, and the shoulder's first body (a
    // massless link alone) has exactly it.
    let arm = human_arm();
    let first = &arm.bodies()[0];
    assert_eq!(first.mass, 0.0);
    assert!(
        (first.inertia - humotion_model::nalgebra::Matrix3::identity() * 1e-4).norm() < 1e-15,
        "{first:?}"
    );
}

#[test]
fn the_mass_matrix_stays_regular_at_singular_postures() {
    let arm = human_arm();
    let rest = [0.0, 0.3, 0.0, 1.2, 0.0, 0.0, 0.0];
    // Shoulder gimbal lock (abduction 90°: flexion and rotation axes align), a straight
    // elbow, and both with the wrist's axes aligned too.
    let singular: [(&str, [f64; 7]); 3] = [
        ("gimbal lock", [0.4, std::f64::consts::FRAC_PI_2, 0.0, 1.2, 0.0, 0.0, 0.0]),
        ("straight elbow", [0.4, 0.3, 0.2, 0.0, 0.0, 0.0, 0.0]),
        ("gimbal lock, straight elbow", [0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ];
    let regular = smallest_eigenvalue(&arm, &rest);
    for (what, q) in singular {
        let smallest = smallest_eigenvalue(&arm, &q);
        // The massless links' 1e-4 kg·m² bounds it from below; without them it was ~1e-17.
        assert!(smallest > 5e-5, "{what}: smallest eigenvalue of M {smallest:e} (at rest {regular:e})");
        // Forward dynamics works there and inverts inverse dynamics.
        let mut ws = Workspace::new(&arm);
        let qd = [0.3, -0.2, 0.5, 0.1, -0.4, 0.2, 0.1];
        arm.update(&mut ws, &q, &qd).unwrap();
        let tau = [1.0, -2.0, 0.5, 0.3, 0.1, -0.05, 0.02];
        let mut qdd = [0.0; 7];
        arm.forward_dynamics(&mut ws, &tau, &mut qdd).unwrap_or_else(|e| panic!("{what}: {e}"));
        let mut back = [0.0; 7];
        arm.update(&mut ws, &q, &qd).unwrap();
        arm.inverse_dynamics(&mut ws, &qdd, &mut back);
        for j in 0..7 {
            // Damping: forward dynamics subtracts D q̇, inverse dynamics does not add it.
            let expected = tau[j] - arm.joints()[j].damping * qd[j];
            assert!((back[j] - expected).abs() < 1e-8, "{what}: joint {j}: {} vs {expected}", back[j]);
        }
    }
    // A real robot at its kinematic singularity (the iiwa stretched straight up): its mass
    // matrix stays positive definite, as every link has mass and inertia.
    let iiwa = iiwa();
    let straight = vec![0.0; iiwa.dof()];
    assert!(smallest_eigenvalue(&iiwa, &straight) > 1e-4);
    let mut ws = Workspace::new(&iiwa);
    iiwa.update(&mut ws, &straight, &straight).unwrap();
    let mut qdd = vec![0.0; iiwa.dof()];
    iiwa.forward_dynamics(&mut ws, &vec![0.5; iiwa.dof()], &mut qdd).unwrap();
    assert!(qdd.iter().all(|a| a.is_finite()));
}

#[test]
fn the_pass_at_rest_is_the_full_pass_with_zero_velocities() {
    for (name, chain) in robots() {
        let mut rng = Lcg(11);
        let q = rng.posture(&chain);
        let n = chain.dof();
        let (mut full, mut rest) = (Workspace::new(&chain), Workspace::new(&chain));
        // The full pass at some velocity first, so that stale velocity terms would show.
        chain.update(&mut rest, &q, &rng.vector(n, 1.0)).unwrap();
        chain.update_at_rest_unchecked(&mut rest, &q);
        chain.update(&mut full, &q, &vec![0.0; n]).unwrap();
        assert_eq!(chain.mass_matrix(&mut full).clone(), chain.mass_matrix(&mut rest).clone(), "{name}");
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        chain.nonlinear_effects(&mut full, &mut a);
        chain.nonlinear_effects(&mut rest, &mut b);
        assert_eq!(a, b, "{name}: h(q, 0) = g(q) either way");
        let tip = chain.tip();
        assert_eq!(chain.frame_velocity(&full, &tip), chain.frame_velocity(&rest, &tip), "{name}");
    }
}
