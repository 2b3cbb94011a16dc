//! SUNDIALS IDA wrapper.
