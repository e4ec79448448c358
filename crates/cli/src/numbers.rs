//! Running generic code in the number type the user chose.

use crate::args::NumberType;
use jungck_core::real::Real;
use jungck_mpfr::Mpfr;

/// Code generic over the number type, called back with the concrete type.
pub trait WithReal {
    type Output;
    fn run<R: Real>(self, ctx: R::Ctx) -> Self::Output;
}

pub fn with_real<F: WithReal>(nt: NumberType, f: F) -> F::Output {
    match nt {
        NumberType::F32 => f.run::<f32>(()),
        NumberType::F64 => f.run::<f64>(()),
        NumberType::Mpfr(bits) => f.run::<Mpfr>(bits),
    }
}
