//! Cross-process integration tests live in tests/.
