//! ros glue
