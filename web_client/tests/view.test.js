// Camera framing (Viewport fitPoints): every point inside the view, the shape filling it.
import { describe, expect, it } from 'vitest';
import { PerspectiveCamera, Vector3 } from 'three';
import { fitPoints } from '../src/view/Viewport.js';

// Projects flat xyz arrays with a camera placed as fitPoints says; returns NDC extents.
function ndcExtent( sets, fit, direction, fov, aspect ) {

	const cam = new PerspectiveCamera( fov, aspect, fit.distance / 1000, fit.distance * 10 );
	cam.position.copy( fit.target ).addScaledVector( new Vector3().fromArray( direction ).normalize(), fit.distance );
	cam.up.set( 0, 1, 0 );
	cam.lookAt( fit.target );
	cam.updateMatrixWorld();
	cam.updateProjectionMatrix();
	const e = { x0: Infinity, x1: - Infinity, y0: Infinity, y1: - Infinity };
	const v = new Vector3();
	for ( const a of sets ) {

		for ( let i = 0; i < a.length; i += 3 ) {

			v.set( a[ i ], a[ i + 1 ], a[ i + 2 ] ).project( cam );
			e.x0 = Math.min( e.x0, v.x );
			e.x1 = Math.max( e.x1, v.x );
			e.y0 = Math.min( e.y0, v.y );
			e.y1 = Math.max( e.y1, v.y );

		}

	}

	return e;

}

// A lumpy, off-centre point cloud (a stretched sphere far from the origin) and a second copy
// moved away from it, like the A and B shapes of a morph.
function cloud( offset, stretch ) {

	const out = [];
	for ( let i = 0; i < 400; i ++ ) {

		const u = ( i * 0.618034 ) % 1, w = ( i * 0.41421 ) % 1;
		const th = 2 * Math.PI * u, ph = Math.acos( 2 * w - 1 );
		out.push( offset[ 0 ] + stretch[ 0 ] * Math.sin( ph ) * Math.cos( th ), offset[ 1 ] + stretch[ 1 ] * Math.cos( ph ), offset[ 2 ] + stretch[ 2 ] * Math.sin( ph ) * Math.sin( th ) );

	}

	return new Float32Array( out );

}

describe( 'fitPoints', () => {

	const sets = [ cloud( [ 10, - 4, 2 ], [ 1, 2.5, 0.7 ] ), cloud( [ 13, - 3, 1 ], [ 1.5, 1, 1 ] ) ];
	const cases = [ [ [ 0.35, 0.25, 1 ], 2.4, 0 ], [ [ 1, 0.2, 0 ], 1.2, 0.06 ], [ [ - 0.3, 0.9, 0.2 ], 0.8, 0.1 ] ];
	for ( const [ direction, aspect, inset ] of cases ) {

		it( `frames both shapes from ${ direction } at aspect ${ aspect } below a ${ inset } inset`, () => {

			const margin = 0.06;
			const fit = fitPoints( sets, direction, new Vector3( 0, 1, 0 ), 40, aspect, margin, inset );
			const e = ndcExtent( sets, fit, direction, 40, aspect );
			// Inside the view with the margins (the same in pixels on every side) and the top band kept ...
			const mx = 2 * margin * Math.min( 1, 1 / aspect ), my = 2 * margin, eps = 1e-3;
			expect( e.x0 ).toBeGreaterThanOrEqual( - 1 + mx - eps );
			expect( e.x1 ).toBeLessThanOrEqual( 1 - mx + eps );
			expect( e.y0 ).toBeGreaterThanOrEqual( - 1 + my - eps );
			expect( e.y1 ).toBeLessThanOrEqual( 1 - my - 2 * inset + eps );
			// ... filling it along one axis, centred in what is left.
			const fillX = ( e.x1 - e.x0 ) / ( 2 - 2 * mx ), fillY = ( e.y1 - e.y0 ) / ( 2 - 2 * my - 2 * inset );
			expect( Math.max( fillX, fillY ) ).toBeGreaterThan( 0.97 );
			expect( Math.abs( e.x0 + e.x1 ) / 2 ).toBeLessThan( 0.02 );
			expect( Math.abs( ( e.y0 + e.y1 ) / 2 + inset ) ).toBeLessThan( 0.02 );

		} );

	}

	it( 'returns null without points', () => {

		expect( fitPoints( [ new Float32Array( 0 ) ], [ 0, 0, 1 ], new Vector3( 0, 1, 0 ), 40, 1 ) ).toBeNull();

	} );

} );
