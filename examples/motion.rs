fn main() {
    let p = std::env::args().nth(1).unwrap();
    let m = rigmap::source::read_motion(std::path::Path::new(&p)).unwrap();
    println!(
        "{} frames, last t {:.3}",
        m.frames.len(),
        m.frames.last().unwrap().time_s
    );
    let s = m.profile.skeleton();
    for f in [0, m.frames.len() / 2] {
        for (j, js) in s.joints.iter().zip(&m.frames[f].joints) {
            print!(
                "{}({:.2},{:.2},{:.2}) ",
                j.name, js.position.x, js.position.y, js.position.z
            );
        }
        println!();
    }
}
