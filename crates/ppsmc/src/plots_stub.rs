//! temporary
use ppsmc_sim::trace::Trace;
pub struct Series<'a> {
    pub label: String,
    pub trace: &'a Trace,
}
pub fn second_order_figure(_: &std::path::Path, _: &str, _: &[Series<'_>]) -> anyhow::Result<()> {
    Ok(())
}
pub fn first_order_figure(
    _: &std::path::Path,
    _: &str,
    _: &[Series<'_>],
    _: &[String],
) -> anyhow::Result<()> {
    Ok(())
}
