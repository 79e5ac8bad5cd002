// What the net still needs, said before the first try: from the genus of the chosen meshes, the
// picking mode and the net so far. Also the farthest-from-any-feature vertex of a mesh (where a
// failed net completion most likely lacks a feature: the engine's error names no place).

/** Fewest features net completion ("pairs only") accepts on a surface of `genus`. */
export function completionMinimum( genus ) {

	return genus === 0 ? 3 : genus === 1 ? 7 : null;

}

/**
 * One or two short sentences: what to pick next. `genus` { a, b } (null: not chosen), `mode`
 * (single, multi, loop, pairs), `features` and `chains` counts, `decomposed` (the net as it is now
 * has patches). Returns { text, level } with
 * level 'warn' when the meshes cannot be morphed as chosen.
 */
export function netGuidance( { genus = { a: null, b: null }, mode = 'single', features = 0, chains = 0, decomposed = false } ) {

	const ga = genus.a, gb = genus.b;
	if ( ga === null || ga === undefined || gb === null || gb === undefined ) return { text: 'Choose or upload meshes A and B.', level: 'info' };
	if ( ga !== gb ) return { text: 'A has genus ' + ga + ', B genus ' + gb + ': they cannot be morphed. Choose two meshes of the same genus.', level: 'warn' };
	if ( decomposed ) return { text: 'Patches ready: Run computes the morph (an edit of the net needs a new Decompose).', level: 'info' };
	const have = features + ' feature' + ( features === 1 ? '' : 's' ) + ( chains ? ', ' + chains + ' chain' + ( chains === 1 ? '' : 's' ) : '' ) + ' so far.';
	if ( ga > 1 ) return { text: 'Genus ' + ga + ': draw every chain yourself (pairs only works on genus 0 and 1). ' + have, level: 'info' };
	if ( ga === 1 ) {

		const where = 'Genus 1 (a ring): use pairs only with at least 7 features, better 10–20, spread all the way around the ring: some around the hole (inner rim), some on the outer rim, on both the top and the bottom side.';
		if ( mode !== 'pairs' ) return { text: where + ' Drawn chains must cut the handle themselves. ' + have, level: 'info' };
		return { text: where + ' ' + have + ( features >= 7 ? ' Then Decompose.' : ' ' + ( 7 - features ) + ' more at least.' ), level: 'info' };

	}

	if ( mode === 'pairs' ) return { text: 'Pairs only: at least 3 features, spread over the whole surface; the server adds the chains. ' + have + ( features >= 3 ? ' Then Decompose.' : '' ), level: 'info' };
	if ( features < 2 ) return { text: 'Pick at least 2 feature pairs and join them by chains (or use pairs only with at least 3). ' + have, level: 'info' };
	if ( chains === 0 ) return { text: 'Join the features by chains (click one feature, then another), or use pairs only. ' + have, level: 'info' };
	return { text: have + ' Decompose to see the patches.', level: 'info' };

}

/**
 * Why the net cannot be sent yet (a short sentence with what to do), or null: the server would
 * answer "the net has no chains" or "needs at least N features" otherwise.
 */
export function netProblem( { genus = null, pairsOnly = false, features = 0, chains = 0 } ) {

	const min = completionMinimum( genus );
	if ( pairsOnly ) {

		if ( min !== null && features < min ) return 'Pairs only needs at least ' + min + ' features on genus ' + genus + ', the net has ' + features + ( genus === 1 ? ': spread them around the hole, the outer rim and both sides.' : ': spread them over the surface.' );
		return null;

	}

	if ( chains === 0 ) return 'The net has no chains: add a second feature pair and a chain between them, or use pairs only with at least ' + ( min || 3 ) + ' features.';
	return null;

}

/**
 * The vertex of `positions` (flat xyz) farthest from every vertex in `featureVertices`
 * (straight-line distance): the middle of the largest region without features. -1 without features.
 */
export function farthestFromFeatures( positions, featureVertices ) {

	const f = featureVertices.filter( ( v ) => Number.isInteger( v ) && 3 * v + 2 < positions.length );
	if ( ! f.length ) return - 1;
	let best = - 1, bestD = - 1;
	for ( let v = 0; 3 * v + 2 < positions.length; v ++ ) {

		let d = Infinity;
		for ( const u of f ) {

			const dx = positions[ 3 * v ] - positions[ 3 * u ], dy = positions[ 3 * v + 1 ] - positions[ 3 * u + 1 ], dz = positions[ 3 * v + 2 ] - positions[ 3 * u + 2 ];
			const q = dx * dx + dy * dy + dz * dz;
			if ( q < d ) d = q;

		}

		if ( d > bestD ) {

			bestD = d;
			best = v;

		}

	}

	return best;

}
