use wetfoam::harness::{run, scene};
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sc = scene::load(std::path::Path::new(&args[0]), &args[1..]).unwrap();
    let out = run::run(&sc).unwrap();
    println!("{:?}", out.summary);
    for (k, h) in out.report.history.iter().enumerate() {
        print!("{k}:{h:.2e} ");
    }
    println!();
}
