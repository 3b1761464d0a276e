use vibrobox_core::{Engine, EngineConfig};
fn main() {
    let mut e = Engine::new(EngineConfig::paper_bed(4.0)).unwrap();
    let mut last = std::collections::VecDeque::new();
    loop {
        match e.step() {
            Ok(k) => { last.push_back((e.time(), k)); if last.len() > 20 { last.pop_front(); } }
            Err(err) => { println!("{err}"); for (t, k) in &last { println!("{t:.17e} {k:?}"); } 
                if let Some((_, vibrobox_core::EventKind::PistonSearch{i}|vibrobox_core::EventKind::PistonCollision{i}|vibrobox_core::EventKind::StalePair{i}|vibrobox_core::EventKind::CellCrossing{i}|vibrobox_core::EventKind::LidCollision{i})) = last.back() { println!("{:?} piston z {}", e.disks()[*i], e.piston_height(e.time())); }
                if let Some((_, vibrobox_core::EventKind::PairCollision{i,j})) = last.back() { println!("{:?}\n{:?}", e.disks()[*i], e.disks()[*j]); }
                break; }
        }
    }
}
