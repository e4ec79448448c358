mod common;
use common::{mandel, spec};
use jungck::core::{Decimal, SchemeKind, SchemeParams};
use jungck::render::DeepOptions;
use jungck::render::deep::Prepared;

#[test]
#[ignore]
fn px() {
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    let p = SchemeParams::new(SchemeKind::Picard, 2, d("1"), d("1"), d("1")).unwrap();
    let e = |k: &str| std::env::var(k).unwrap();
    let s = spec(
        &p,
        mandel(),
        &e("C"),
        &e("R"),
        e("W").parse().unwrap(),
        e("H").parse().unwrap(),
        e("M").parse().unwrap(),
    );
    let prep = Prepared::new(&s, DeepOptions::default(), 8 << 30, None).unwrap();
    for line in std::fs::read_to_string(e("PX")).unwrap().lines() {
        let v: Vec<u32> = line
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        println!("{} {} {}", v[0], v[1], prep.mpfr_count(v[0], v[1]));
    }
}
