//! The command-line contract: exit statuses, JSON fields, bad input.
