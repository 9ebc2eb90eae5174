"""Who may do what: tokens and roles, the control lease, the audit log."""
