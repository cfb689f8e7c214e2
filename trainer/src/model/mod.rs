//! Network description (presets and JSON model configs) and the burn module built from it.

mod net;
mod plan;
mod presets;
mod spec;

pub use net::{
    CentreCropLayer, ConvBlock, CorrelationLayer, DenseBlock, ExpectedShiftLayer, MapLayer, Net,
    SiameseTower, VecLayer,
};
pub use presets::PRESETS;
pub use spec::{Activation, InitSpec, LayerSpec, ModelSpec, Padding, PoolKind};

#[cfg(test)]
mod tests {
    use burn::module::Module;
    use burn::tensor::{Device, Tensor};

    use super::*;

    #[test]
    fn thesis_presets_have_the_expected_sizes() {
        let device = Device::flex();
        let a = ModelSpec::preset("thesis-a")
            .unwrap()
            .build([1, 48, 128], 1, &device)
            .unwrap();
        // conv 1→32 5×5: 832, conv 32→64 5×5: 51 264, dense 64·12·32 → 1: 24 577.
        assert_eq!(a.num_params(), 832 + 51_264 + 24_577);
        let b = ModelSpec::preset("thesis-b")
            .unwrap()
            .build([3, 48, 128], 3, &device)
            .unwrap();
        assert_eq!(
            b.num_params(),
            2_432 + 51_264 + 102_464 + (64 * 6 * 16 + 1) * 3
        );
        let y = b.forward(Tensor::zeros([2, 3, 48, 128], &device));
        assert_eq!(y.dims(), [2, 3]);
    }

    #[test]
    fn json_config_parses_and_rejects_bad_order() {
        let spec: ModelSpec = serde_json::from_str(
            r#"{"layers":[{"type":"conv","filters":4,"kernel":3,"activation":"elu"},
            {"type":"pool","kind":"avg"},{"type":"dense","units":5,"activation":"softsign"},
            {"type":"dropout","rate":0.5}],"output_activation":"exponential"}"#,
        )
        .unwrap();
        let net = spec.build([1, 4, 6], 2, &Device::flex()).unwrap();
        // conv 1→4 3×3 = 40, dense 4·2·3 → 5 = 125, out 5 → 2 = 12.
        assert_eq!(net.num_params(), 40 + 125 + 12);
        let bad: ModelSpec = serde_json::from_str(
            r#"{"layers":[{"type":"dense","units":5},{"type":"conv","filters":4}]}"#,
        )
        .unwrap();
        let e = bad.check([1, 8, 8]).unwrap_err().to_string();
        assert!(e.contains("layer 2"), "{e}");
        assert!(serde_json::from_str::<ModelSpec>(r#"{"layers":[{"type":"lstm"}]}"#).is_err());
    }
}
