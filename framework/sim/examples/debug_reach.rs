use humotion_computed_torque::{ComputedTorque, Params};
use humotion_sdk::Sample;
use humotion_sim::{ArmSpec, SimSettings, Simulator};
fn main() {
    let spec = ArmSpec::human();
    let mut sim = Simulator::new(spec.clone(), SimSettings::default()).unwrap();
    let start = sim.hand_pose(&spec.rest_posture).unwrap().translation.vector;
    println!("rest hand {start}");
    let delta = [0.15, 0.05, 0.20];
    let traj: Vec<Sample> = (0..=500).map(|i| {
        let t = i as f64 * 0.01; let s = t / 5.0;
        let (p, v, a) = (10.0*s.powi(3)-15.0*s.powi(4)+6.0*s.powi(5), (30.0*s.powi(2)-60.0*s.powi(3)+30.0*s.powi(4))/5.0, (60.0*s-180.0*s.powi(2)+120.0*s.powi(3))/25.0);
        let mut x = Sample { t, ..Sample::default() };
        for d in 0..3 { x.position[d] = start[d] + delta[d]*p; x.velocity[d] = delta[d]*v; x.acceleration[d] = delta[d]*a; }
        x }).collect();
    let mut c = ComputedTorque::new(humotion_model::human_arm(), Params::default(), &spec.rest_posture, &[]).unwrap();
    let r = sim.run(&mut c, &traj, 3, &[], 0.0, |row| if (row.t * 1000.0).round() as usize % 1000 == 0 { println!("t {:.3} q {:?} tau {:?} hand {:?} ref {:?}", row.t, row.q.iter().map(|v| (v*100.0).round()/100.0).collect::<Vec<_>>(), row.tau.iter().map(|v| (v*100.0).round()/100.0).collect::<Vec<_>>(), &row.hand[..3], &row.reference[..3]) });
    println!("{r:?}");
}
