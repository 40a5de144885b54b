//! No algorithm allocates on the heap once `Data` exists (counted by a global allocator).

use nalgebra::{DMatrix, DVector, Rotation3, Vector3};
use spacehil_multibody as mb;

use spacehil_testkit::allocations;

#[global_allocator]
static GLOBAL: spacehil_testkit::Counting = spacehil_testkit::Counting;

#[test]
fn algorithms_do_not_allocate() {
    let m = mb::Model::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/servicer_7dof.urdf"
    ))
    .unwrap();
    let mut d = mb::Data::new(&m);
    let q = mb::Configuration {
        base_com_inertial: Vector3::new(0.1, 0.2, 0.3),
        rot_base_to_inertial: Rotation3::from_euler_angles(0.1, 0.2, 0.3).into_inner(),
        joint_positions: DVector::from_element(7, 0.3),
    };
    let u = mb::GenVelocity::from_vector(DVector::from_element(13, 0.1));
    let tau = mb::GenForce::from_vector(DVector::from_element(13, 1.0));
    let udot = mb::GenAcceleration::from_vector(DVector::from_element(13, 0.5));
    let zero = mb::GenAcceleration::zeros(&m);
    let ext = vec![mb::LinkWrench::default(); m.links().len()];
    let mut jac = DMatrix::zeros(6, 13);
    let ee = m.link_id("ee_link").unwrap();
    let before = allocations();
    for _ in 0..10 {
        mb::aba(&m, &mut d, &q, &u, &tau, Some(&ext));
        mb::rnea(&m, &mut d, &q, &u, &udot, Some(&ext));
        mb::bias_forces(&m, &mut d, &q, &u, &zero);
        mb::crba(&m, &mut d, &q);
        mb::cim(&m, &mut d, &q, &u);
        mb::system_momentum(&m, &mut d, &q, &u);
        mb::forward_kinematics(&m, &mut d, &q);
        mb::velocities(&m, &mut d, &u);
        mb::link_jacobian(&m, &d, ee, &mut jac);
        mb::accelerations(&m, &mut d, &udot);
        std::hint::black_box(mb::point_acceleration(
            &m,
            &d,
            ee,
            &nalgebra::Vector3::zeros(),
        ));
        std::hint::black_box(mb::link_pose(&m, &d, ee));
    }
    let after = allocations();
    assert_eq!(after - before, 0, "heap allocations inside the algorithms");
}
