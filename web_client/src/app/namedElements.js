// Which feature or patch an error from the server names, so the page can highlight it.

/**
 * The feature and patch an error names: from details ({ feature, patch, features: [..] }) or
 * from the message ("feature 3", "patch 2").
 */
export function namedElements( e ) {

	const out = { feature: - 1, patch: - 1 };
	const d = e && e.details ? e.details : {};
	if ( Number.isInteger( d.feature ) ) out.feature = d.feature;
	else if ( Array.isArray( d.features ) && Number.isInteger( d.features[ 0 ] ) ) out.feature = d.features[ 0 ];
	if ( Number.isInteger( d.patch ) ) out.patch = d.patch;
	if ( Array.isArray( d.chain ) && d.chain.length === 2 && d.chain.every( Number.isInteger ) ) out.chain = d.chain.slice();
	const msg = e && e.message ? e.message : '';
	if ( out.feature < 0 ) {

		const m = /\bfeatures?\s+(\d+)/i.exec( msg ) || /\bfeatures\[(\d+)\]/.exec( msg );
		if ( m ) out.feature = parseInt( m[ 1 ], 10 );

	}

	if ( out.patch < 0 ) {

		const m = /\bpatch\s+(\d+)/i.exec( msg );
		if ( m ) out.patch = parseInt( m[ 1 ], 10 );

	}

	return out;

}
